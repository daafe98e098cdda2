"""How long each command line takes to answer ``--help`` (a fresh process per call, as a user runs it).

    python -m benchmarks.cli_help [repeats=3] [commands=[eval,tasks.generate]]

Prints a Markdown table of the median seconds per command. The commands parse their settings before they import
torch or ManiSkill (``tests/test_cli_help.py`` checks the imports), so each answer is the interpreter's start-up
and the standard library's imports.
"""
from __future__ import annotations

import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from sam2act_ms.utils.cli import InputError, at_least, parse_command, setting

REPO = Path(__file__).resolve().parents[1]

COMMANDS = (
    "trainer.stage1", "trainer.stage2", "trainer.bench",
    "tasks.generate", "tasks.demo_gallery", "tasks.perturbation_gallery", "tasks.replay", "tasks.export_lerobot",
    "tasks.colosseum.gallery", "tasks.colosseum.measure", "tasks.perturbations.report",
    "eval", "eval.colosseum", "eval.memorybench", "eval.offline", "eval.publish",
    "benchmarks.env_steps", "benchmarks.memory", "benchmarks.models", "benchmarks.renderer",
    "benchmarks.variation_signature", "benchmarks.eval_workers", "benchmarks.cli_help",
    "scripts/make_training_pictures.py", "scripts/make_virtual_views.py", "scripts/colosseum_instruction_choices.py",
)
"""Every command line of the project: ``python -m <module>``, or ``python <path>`` for a script."""


@dataclass
class CliHelpConfig:
    repeats: int = setting(3, help="calls per command; the median is printed")
    commands: list[str] = setting(factory=lambda: list(COMMANDS), help="the commands to time")

    def check(self) -> None:
        at_least("repeats", self.repeats, 1)
        unknown = sorted(set(self.commands) - set(COMMANDS))
        if unknown:
            raise InputError(f"commands: unknown {unknown}; allowed: {list(COMMANDS)}")


def command_argv(prog: str, *args: str) -> list[str]:
    """The argv that runs ``prog`` as a user does."""
    target = [str(REPO / prog)] if prog.endswith(".py") else ["-m", prog]
    return [sys.executable, *target, *args]


def help_seconds(prog: str) -> float:
    start = time.perf_counter()
    subprocess.run(command_argv(prog, "--help"), cwd=REPO, capture_output=True, check=True, timeout=120)
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    config = parse_command("benchmarks.cli_help", __doc__, CliHelpConfig, argv)
    print("| command | --help seconds (median) |\n|---|---|")
    for prog in config.commands:
        seconds = statistics.median(help_seconds(prog) for _ in range(config.repeats))
        print(f"| `{prog}` | {seconds:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
