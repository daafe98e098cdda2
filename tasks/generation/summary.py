"""The totals of a run of ``tasks.generate`` (``<out>/<task>/summary.json``), read back from the records on disk,
so a resumed or merged run sums up every seed, not only those it generated itself."""
from __future__ import annotations

import json
from typing import Any

import numpy as np

from sam2act_ms.data.episode_file import episode_paths, episode_status
from tasks.generation.config import GenerateConfig

SLOWEST_REPORTED = 3
"""How many of the slowest seeds (generation seconds, solved or failed) the summary lists."""


def summarize(config: GenerateConfig) -> dict[str, Any]:
    """Totals over the seeds of the run (``config.seeds()``: the requested range, or its shard's part): successes,
    keyframe and step counts, variations, failures with their reasons, and the slowest seeds."""
    keyframes, steps, failures, variations, timed = [], [], [], {}, []
    seeds = config.seeds()
    for seed in seeds:
        status, detail = episode_status(config.task_dir, seed)
        paths = episode_paths(config.task_dir, seed)
        if status == "complete":
            record = json.loads(paths["json"].read_text())
            seconds = record["sam2act_ms"].get("generation_seconds")
            keyframes.append(record["sam2act_ms"]["num_keyframes"])
            steps.append(record["episodes"][0]["elapsed_steps"])
            variation = record["sam2act_ms"].get("variation")
            variations[str(variation)] = variations.get(str(variation), 0) + 1
        else:
            failures.append({"seed": seed, "status": status, "reason": detail})
            seconds = json.loads(paths["failed"].read_text()).get("generation_seconds") if status == "failed" else None
        if seconds is not None:
            timed.append({"seed": seed, "seconds": seconds, "status": status})
    summary = {
        "task": config.task,
        "seed_start": config.seed_start,
        "episodes_requested": len(seeds),
        "episodes_succeeded": len(keyframes),
        "success_rate": len(keyframes) / len(seeds) if seeds else None,
        "keyframes_mean": float(np.mean(keyframes)) if keyframes else None,
        "keyframes_min": int(np.min(keyframes)) if keyframes else None,
        "keyframes_max": int(np.max(keyframes)) if keyframes else None,
        "steps_mean": float(np.mean(steps)) if steps else None,
        "variations": variations,
        "failures": failures,
        "slowest": sorted(timed, key=lambda row: -row["seconds"])[:SLOWEST_REPORTED],
    }
    if config.shard is not None:
        summary["shard"] = {"index": config.shard[0], "count": config.shard[1], "episodes": config.episodes}
    return summary
