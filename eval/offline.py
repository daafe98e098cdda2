"""Open-loop (teacher-forced) metrics of a trained SAM2Act / SAM2Act+ checkpoint on held-out demos, as a report.

    python -m eval.offline checkpoint=runs/stage1/checkpoints/last.pt demos=data/demos_test
                           [tasks=ReopenDrawer-v1,PutBlockBack-v1] [episodes=N] [out=runs/offline]

Every committed episode under <demos>/<task>/episodes (make them with
``python -m tasks.generate seed_start=1000000 out=data/demos_test``) is scored teacher-forced
(``eval.open_loop``: translation error of the coarse and the fine point, rotation, gripper, collision, and the
memory decision after the cue). Writes <out>/offline.json and <out>/offline.md (``eval.offline_report``), per task
and per keyframe index.
"""
from __future__ import annotations

import logging
import sys
from dataclasses import dataclass
from pathlib import Path

from sam2act_ms.data.seeds import TEST_SEED_START
from sam2act_ms.utils.cli import (InputError, at_least, check_input_file, check_output_dir, command_name,
                                  input_errors, one_of, parse_command, setting)
from sam2act_ms.utils.device import DEVICES

PROG = "eval.offline"


@dataclass
class OfflineConfig:
    checkpoint: str = setting(help="a trainer checkpoint (stage 1 or stage 2, e.g. runs/stage1/checkpoints/last.pt) "
                                   "or published weights (.safetensors)")
    demos: str = setting(help="demos root holding <task>/episodes (held-out test demos)")
    tasks: list[str] | None = setting(None, help="tasks to score (null: the checkpoint's tasks that the demos hold, "
                                                 "else every task they hold)")
    episodes: int | None = setting(None, help="at most N episodes per task (null: all)")
    out: str = setting("runs/offline", help="folder for offline.json and offline.md")
    device: str = setting("auto", help="where the policy runs: auto (cuda when available), cpu or cuda")
    clear_memory_at_decision: bool = setting(False, help="SAM2Act+: empty the memory bank just before each memory "
                                                         "decision (an ablation: a decision still right without "
                                                         "memory was read off the scene)")

    def check(self) -> None:
        at_least("episodes", self.episodes, 1)
        one_of("device", self.device, DEVICES)
        if self.tasks is not None and not self.tasks:
            raise InputError("tasks=[] names no task; leave it out for the checkpoint's tasks")
        check_input_file(self.checkpoint, "checkpoint")
        check_output_dir(self.out, "out")


def tasks_with_episodes(root: Path) -> list[str]:
    """The task folders under ``root`` with at least one committed episode record, sorted."""
    from sam2act_ms.data.episode_file import EPISODES_DIRNAME

    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir()
                  if (p / EPISODES_DIRNAME).is_dir() and any((p / EPISODES_DIRNAME).glob("seed_*.json")))


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, OfflineConfig, argv)
    with input_errors(command_name(PROG)):
        import torch

        from eval.held_out_demos import load_eval_episodes
        from eval.offline_report import markdown_report
        from eval.records import RESULTS_FORMAT_VERSION
        from eval.open_loop import offline_metrics
        from sam2act_ms.data.episode_file import EPISODES_DIRNAME, CorruptEpisodeError
        from sam2act_ms.models.checkpoint import load_policy
        from sam2act_ms.utils.device import resolve_device
        from sam2act_ms.utils.io import write_bytes_atomic, write_json_atomic

        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
        demos = Path(config.demos)
        available = tasks_with_episodes(demos)
        if not available:
            raise InputError(f"demos={config.demos!r} holds no <task>/{EPISODES_DIRNAME}/ with committed episodes; "
                             f"generate them with `python -m tasks.generate tasks=<id> seed_start={TEST_SEED_START} "
                             f"out={config.demos}`")
        unknown = [t for t in config.tasks or [] if t not in available]
        if unknown:
            raise InputError(f"tasks: {', '.join(unknown)} not in {config.demos}; it holds episodes of "
                             f"{', '.join(available)}")
        device = resolve_device(config.device)
        try:
            policy, info = load_policy(config.checkpoint, device)
        except (FileNotFoundError, ValueError) as e:
            raise InputError(f"checkpoint={config.checkpoint!r}: {e}") from e
        if config.clear_memory_at_decision and not policy.has_memory:
            raise InputError(f"clear_memory_at_decision: {config.checkpoint} is a {info['stage']} checkpoint "
                             "without a memory; give a stage-2 (SAM2Act+) one")
        tasks = config.tasks or [t for t in info["data"].get("tasks", []) if t in available] or available
        try:
            episodes = load_eval_episodes(demos, tasks, config.episodes, cameras=list(policy.cfg.render.cameras),
                                          progress=True)
        except (KeyError, ValueError, CorruptEpisodeError) as e:
            raise InputError(f"demos={config.demos!r}: {e.args[0] if isinstance(e, KeyError) else e}") from e
    torch.manual_seed(0)
    result = offline_metrics(policy, episodes, progress=True,
                             clear_memory_at_decision=config.clear_memory_at_decision)
    report = {"format_version": RESULTS_FORMAT_VERSION,
              "checkpoint": {"path": str(Path(config.checkpoint).resolve()), "stage": info["stage"],
                             "step": info["step"], "saved_at": info.get("saved_at")},
              "demos": str(demos.resolve()), "episodes_per_task": config.episodes,
              "memory_cleared_at_decision": config.clear_memory_at_decision, **result}
    out = Path(config.out)
    write_json_atomic(out / "offline.json", report)
    markdown = markdown_report(report)
    write_bytes_atomic(out / "offline.md", markdown.encode())
    print(markdown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
