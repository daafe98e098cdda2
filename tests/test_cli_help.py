"""Every command line has the one style (``[--config FILE.yaml] [key=value ...]``): ``--help`` lists each setting
with its default and answers before torch or ManiSkill is imported; the same things have the same names across
commands; an old-style flag or an unknown setting is one line on stderr and exit status 2.

Each command runs as a user runs it, in its own process. How long ``--help`` takes: ``benchmarks/cli_help.py``."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from benchmarks.cli_help import COMMANDS, command_argv

REPO = Path(__file__).resolve().parents[1]

HEAVY = ("torch", "mani_skill", "sapien", "gymnasium", "tensordict", "torchrl", "sam2", "cv2", "h5py")
"""Imported only after the command line is parsed."""
OTHER_SPELLINGS = {
    "task": "tasks", "env_id": "tasks", "env_ids": "tasks", "n_episodes": "episodes", "num_episodes": "episodes",
    "seeds_count": "episodes", "first_seed": "seed_start", "start_seed": "seed_start", "seed_begin": "seed_start",
    "output": "out", "out_dir": "out", "output_dir": "out", "num_workers": "workers", "jobs": "workers",
    "processes": "workers", "procs": "workers", "shards": "shard",
}
"""Names another command might have used for a setting every command calls by the shared name."""


STAGE_YAML = {"trainer.stage1": "configs/train/stage1_cpu.yaml", "trainer.stage2": "configs/train/stage2_cpu.yaml"}
"""The stages need their YAML before an unknown setting can be named."""


def command(prog: str, *args: str, importtime: bool = False) -> subprocess.CompletedProcess:
    argv = command_argv(prog, *args)
    if importtime:
        argv.insert(1, "-X")
        argv.insert(2, "importtime")
    return subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=120)


def usage_name(prog: str) -> str:
    return f"python {prog}" if prog.endswith(".py") else f"python -m {prog}"


def settings_in_help(text: str) -> dict[str, str]:
    """``key -> help`` from the ``settings`` block of a ``--help``."""
    block = text.split("settings (key=value, the default shown):\n", 1)[1].split("\n\n", 1)[0]
    keys: dict[str, str] = {}
    key = None
    for line in block.splitlines():
        if match := re.match(r"  (\S+?)=", line):
            key = match.group(1)
            keys[key] = ""
        elif key is not None:
            keys[key] += line.strip() + " "
    return keys


@pytest.mark.parametrize("prog", COMMANDS)
def test_help_lists_every_setting_before_heavy_imports(prog):
    done = command(prog, "--help", importtime=True)
    assert done.returncode == 0, done.stderr[-2000:]
    out = done.stdout
    assert out.startswith(f"usage: {usage_name(prog)} [--config FILE.yaml] [key=value ...]\n"), out[:300]
    imported = {line.split("|")[-1].strip().split(".")[0] for line in done.stderr.splitlines()
                if line.startswith("import time:") and "|" in line}
    assert not imported & set(HEAVY), f"{prog} --help imported {sorted(imported & set(HEAVY))}"
    assert out.count("\n\nsettings (key=value") == 1 and "Traceback" not in done.stderr
    keys = settings_in_help(out)
    assert keys, out
    for key in keys:
        leaf = key.rsplit(".", 1)[-1]
        assert leaf not in OTHER_SPELLINGS, f"{prog}: {key} is called {OTHER_SPELLINGS[leaf]} in every command"
    undocumented = [k for k, text in keys.items() if not text.strip()]
    assert not undocumented, f"{prog}: settings without help: {undocumented}"


@pytest.mark.parametrize("prog", COMMANDS)
def test_old_style_flags_and_unknown_settings_are_one_line_errors(prog):
    yaml = ["--config", STAGE_YAML[prog]] if prog in STAGE_YAML else []
    for args, needle in ((["--episodes", "3"], "'--episodes' is not an option: settings are key=value"),
                         ([*yaml, "no_such_setting=1"], "no_such_setting")):
        done = command(prog, *args)
        assert done.returncode == 2, (args, done.stderr[-2000:])
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"{usage_name(prog)}: error: ") and needle in lines[0], \
            (args, done.stderr[-2000:])
