"""A closed-loop evaluation's numbers per task (``results.json``'s ``tasks``) and its Markdown table
(``results.md``)."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from eval.rollout import EpisodeResult


def summarize(results: list[EpisodeResult]) -> dict:
    """The episodes of one task -> episodes, successes, success rate, mean keyframes, planning failures, the
    success rate per variation and the memory decisions (``decision_summary``)."""
    by_variation: dict[int, list[bool]] = {}
    for r in results:
        by_variation.setdefault(r.variation, []).append(r.success)
    n = len(results)
    return {
        "episodes": n, "successes": sum(r.success for r in results),
        "success_rate": round(sum(r.success for r in results) / n, 4) if n else None,
        "keyframes_mean": round(float(np.mean([r.keyframes for r in results])), 2) if n else None,
        "planning_failures": sum(r.planning_failures for r in results),
        "per_variation": {str(v): round(sum(s) / len(s), 4) for v, s in sorted(by_variation.items())},
        "closed_loop_decision": decision_summary(results),
    }


def decision_summary(results: list[EpisodeResult]) -> dict | None:
    """MemoryBench: how the episodes' first post-cue decisions went (``eval.rollout.closed_loop_decision``):
    counts of right / wrong / never reached and ``accuracy`` = right / (right + wrong), whose chance level is
    1 / variations. None for tasks without memory decisions."""
    outcomes = [r.closed_loop_decision["outcome"] for r in results if r.closed_loop_decision is not None]
    if not outcomes:
        return None
    right, wrong = outcomes.count("right"), outcomes.count("wrong")
    return {"right": right, "wrong": wrong, "never_reached": outcomes.count("never reached"),
            "accuracy": round(right / (right + wrong), 4) if right + wrong else None}


def markdown_table(setting: str, summaries: dict[str, dict]) -> str:
    lines = [f"Setting `{setting}`", "", "| task | episodes | success rate | per variation | mean keyframes | "
             "planning failures | decision right / wrong / never reached |", "|---|---|---|---|---|---|---|"]
    for task, s in summaries.items():
        per = ", ".join(f"{v}: {rate:.2f}" for v, rate in s["per_variation"].items())
        d = s.get("closed_loop_decision")
        decision = "–" if d is None else f"{d['right']} / {d['wrong']} / {d['never_reached']}"
        rate = "–" if s["success_rate"] is None else f"{s['success_rate']:.2f}"  # None: a shard without seeds
        lines.append(f"| {task} | {s['episodes']} | {rate} | {per} | {s['keyframes_mean']} | "
                     f"{s['planning_failures']} | {decision} |")
    rates = [s["success_rate"] for s in summaries.values() if s["success_rate"] is not None]
    if rates:
        lines.append(f"| **mean** | | **{np.mean(rates):.2f}** | | | | |")
    return "\n".join(lines) + "\n"
