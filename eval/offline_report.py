"""The Markdown of ``python -m eval.offline``'s report (``offline.md``): per task the open-loop metrics of
``eval.open_loop.offline_metrics``, then per task a table per keyframe index."""
from __future__ import annotations

from typing import Any, Mapping

from eval.open_loop import THRESHOLDS_CM


def _fmt(value: float | None, digits: int = 2) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def _cm(stats: dict | None, key: str) -> str:
    return _fmt(stats[key] if stats else None)


def _within(stats: dict | None) -> str:
    return " / ".join(_cm(stats, f"within_{c}cm") for c in THRESHOLDS_CM)


def markdown_report(report: Mapping[str, Any]) -> str:
    """``offline.json``'s report (``offline_metrics``' result with the checkpoint, the demos and the ablation)
    -> ``offline.md``."""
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

