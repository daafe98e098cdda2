"""Open-loop (teacher-forced) metrics of a trained SAM2Act / SAM2Act+ checkpoint on held-out demos, as a report.

    python -m eval.offline --checkpoint runs/stage1/checkpoints/last.pt --demos data/demos_test
                           [--tasks ReopenDrawer-v1 ...] [--episodes N] [--out runs/offline]

Every committed episode under <demos>/<task>/episodes (make them with
``python -m tasks.generate --seed-start 1000000 --out data/demos_test``) is scored teacher-forced
(``eval.open_loop``: translation error of the coarse and the fine point, rotation, gripper, collision, and the
memory decision after the cue). Writes <out>/offline.json and <out>/offline.md, per task and per keyframe index.
"""
from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Any, Mapping

import torch

from eval.open_loop import THRESHOLDS_CM, load_eval_episodes, offline_metrics
from sam2act_ms.data.episode_file import EPISODES_DIRNAME, CorruptEpisodeError
from sam2act_ms.data.seeds import TEST_SEED_START
from sam2act_ms.utils.cli import InputError
from sam2act_ms.utils.device import resolve_device
from sam2act_ms.utils.io import write_bytes_atomic, write_json_atomic

# --------------------------------------------------------------------------------------------------- report
def _fmt(value: float | None, digits: int = 2) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def _cm(stats: dict | None, key: str) -> str:
    return _fmt(stats[key] if stats else None)


def _within(stats: dict | None) -> str:
    return " / ".join(_cm(stats, f"within_{c}cm") for c in THRESHOLDS_CM)


def markdown_report(report: Mapping[str, Any]) -> str:
    lines = ["# Open-loop (teacher-forced) metrics", ""]
    if "checkpoint" in report:
        c = report["checkpoint"]
        lines += [f"Checkpoint `{c.get('path')}` ({c.get('stage')}, step {c.get('step')}), demos "
                  f"`{report.get('demos')}`. Distances in cm to the label keyframe, rotation in degrees.", ""]
    if report.get("memory_cleared_at_decision"):
        lines += ["Ablation: the memory bank was emptied just before each memory decision.", ""]
    lines += ["| task | episodes | steps | coarse cm median | fine cm mean / median | fine within 1 / 2 / 5 cm | "
              "rotation ° median | gripper acc | memory decision (n, chance) |",
              "|---|---|---|---|---|---|---|---|---|"]
    for task, r in report["tasks"].items():
        o, m = r["overall"], r["memory_decision"]
        memory = (f"{m['accuracy']:.2f} (n={m['count']}, chance {m['chance']:.2f})" if m["accuracy"] is not None
                  else "–")
        rot = o["rotation_deg"]["median"] if o["rotation_deg"] else None
        lines.append(f"| {task} | {r['episodes']} | {o['count']} | {_cm(o['coarse_cm'], 'median')} | "
                     f"{_cm(o['fine_cm'], 'mean')} / {_cm(o['fine_cm'], 'median')} | {_within(o['fine_cm'])} | "
                     f"{_fmt(rot, 1)} | {_fmt(o['gripper_acc'])} | {memory} |")
    notes = [f"- {task}: memory decision: {r['memory_decision']['reason']}" for task, r in report["tasks"].items()
             if r["memory_decision"]["reason"]]
    if notes:
        lines += [""] + notes
    for task, r in report["tasks"].items():
        lines += ["", f"## {task} per keyframe", "",
                  "| keyframe | steps | coarse cm median | fine cm median | fine within 2 cm | rotation ° median | "
                  "gripper acc | memory decision (n) |", "|---|---|---|---|---|---|---|---|"]
        for row in r["per_keyframe"]:
            m = row["memory_decision"]
            memory = f"{m['accuracy']:.2f} ({m['count']})" if m else "–"
            rot = row["rotation_deg"]["median"] if row["rotation_deg"] else None
            lines.append(f"| {row['index']} | {row['count']} | {_cm(row['coarse_cm'], 'median')} | "
                         f"{_cm(row['fine_cm'], 'median')} | {_cm(row['fine_cm'], 'within_2cm')} | {_fmt(rot, 1)} | "
                         f"{_fmt(row['gripper_acc'])} | {memory} |")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------------- CLI
def _tasks_with_episodes(root: Path) -> list[str]:
    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir()
                  if (p / EPISODES_DIRNAME).is_dir() and any((p / EPISODES_DIRNAME).glob("seed_*.json")))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m eval.offline", description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    parser.add_argument("--checkpoint", required=True,
                        help="a trainer checkpoint (stage 1 or stage 2) or published weights (.safetensors)")
    parser.add_argument("--demos", required=True, help="demos root holding <task>/episodes (held-out test demos)")
    parser.add_argument("--tasks", nargs="+", default=None,
                        help="default: the checkpoint's tasks that the demos hold, else every task they hold")
    parser.add_argument("--episodes", type=int, default=None, help="at most N episodes per task (default: all)")
    parser.add_argument("--out", default="runs/offline", help="folder for offline.json and offline.md")
    parser.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    parser.add_argument("--clear-memory-at-decision", action="store_true",
                        help="SAM2Act+: empty the memory bank just before each memory decision (an ablation: a "
                             "decision still right without memory was read off the scene)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")

    if args.episodes is not None and args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    checkpoint = Path(args.checkpoint)
    if not checkpoint.is_file():
        parser.error(f"--checkpoint {args.checkpoint}: no such file (expected a trainer checkpoint such as "
                     "runs/stage1/checkpoints/last.pt)")
    demos = Path(args.demos)
    available = _tasks_with_episodes(demos)
    if not available:
        parser.error(f"--demos {args.demos}: holds no <task>/{EPISODES_DIRNAME}/ with committed episodes; generate "
                     f"them with `python -m tasks.generate --task <id> --seed-start {TEST_SEED_START} "
                     f"--out {args.demos}`")
    unknown = [t for t in args.tasks or [] if t not in available]
    if unknown:
        parser.error(f"--tasks {' '.join(unknown)}: not in {args.demos}; it holds episodes of {', '.join(available)}")
    try:
        device = resolve_device(args.device, "--device")
    except InputError as e:
        parser.error(str(e))

    from sam2act_ms.models.checkpoint import load_policy

    try:
        policy, info = load_policy(checkpoint, device)
    except (FileNotFoundError, ValueError) as e:
        parser.error(f"--checkpoint {args.checkpoint}: {e}")
    tasks = args.tasks or [t for t in info["data"].get("tasks", []) if t in available] or available
    try:
        episodes = load_eval_episodes(demos, tasks, args.episodes, cameras=list(policy.cfg.render.cameras),
                                      progress=True)
    except (KeyError, ValueError, CorruptEpisodeError) as e:
        parser.error(f"--demos {args.demos}: {e.args[0] if isinstance(e, KeyError) else e}")
    torch.manual_seed(0)
    if args.clear_memory_at_decision and not policy.has_memory:
        parser.error(f"--clear-memory-at-decision: {args.checkpoint} is a {info['stage']} checkpoint without a "
                     "memory; give a stage-2 (SAM2Act+) one")
    result = offline_metrics(policy, episodes, progress=True, clear_memory_at_decision=args.clear_memory_at_decision)
    report = {"checkpoint": {"path": str(checkpoint.resolve()), "stage": info["stage"], "step": info["step"],
                             "saved_at": info.get("saved_at")},
              "demos": str(demos.resolve()), "episodes_per_task": args.episodes,
              "memory_cleared_at_decision": args.clear_memory_at_decision, **result}
    out = Path(args.out)
    write_json_atomic(out / "offline.json", report)
    markdown = markdown_report(report)
    write_bytes_atomic(out / "offline.md", markdown.encode())
    print(markdown)
    return 0


__all__ = ["main", "markdown_report"]

if __name__ == "__main__":
    sys.exit(main())
