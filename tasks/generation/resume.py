"""What a run of ``tasks.generate`` still has to do: committed episodes and failures recorded by today's
demonstrator code are kept, everything else (partial or altered episodes, records of other code, failures when
``retry_failed``) is deleted and generated again."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from sam2act_ms.data.episode_file import episode_paths, episode_status, load_episode
from sam2act_ms.data.mcap_episode import write_episode_mcap
from tasks.generation.config import GenerateConfig
from tasks.generation.version import demonstrator_version


def seeds_to_generate(config: GenerateConfig) -> tuple[list[int], dict[str, int]]:
    """The seeds of ``config.seeds()`` to generate now, and the counts ``reused``, ``regenerated_corrupt``,
    ``regenerated_stale`` and ``retried_failed``. Deletes the files of every seed it returns; writes a reused
    episode's missing MCAP when ``config.mcap``."""
    task_dir = config.task_dir
    todo: list[int] = []
    counts = {"reused": 0, "regenerated_corrupt": 0, "regenerated_stale": 0, "retried_failed": 0}
    version = demonstrator_version(config.task, config.perturbation is not None)
    for seed in config.seeds():
        status, detail = episode_status(task_dir, seed)
        paths = episode_paths(task_dir, seed)
        if status in ("complete", "failed") and recorded_version(paths, status) != version:
            status = "stale"
            counts["regenerated_stale"] += 1
        if status == "complete":
            counts["reused"] += 1
            if config.mcap and not paths["mcap"].exists():
                write_episode_mcap(load_episode(paths["json"]), paths["mcap"])
            continue
        if status == "failed" and not config.retry_failed:
            counts["reused"] += 1
            continue
        if status == "corrupt":
            print(f"[tasks.generate] seed {seed}: {detail}; regenerating it", file=sys.stderr)
            counts["regenerated_corrupt"] += 1
        if status == "failed":
            counts["retried_failed"] += 1
        for path in paths.values():
            path.unlink(missing_ok=True)
        todo.append(seed)
    if counts["regenerated_stale"]:
        print(f"[tasks.generate] {counts['regenerated_stale']} episode(s) in {task_dir} were recorded by other "
              f"demonstrator code (version {version} now): generating them again", file=sys.stderr)
    return todo, counts


def recorded_version(paths: dict[str, Path], status: str) -> str | None:
    """The ``demonstrator_version`` a committed episode (``status`` "complete") or a failure record holds."""
    if status == "complete":
        return json.loads(paths["json"].read_text())["sam2act_ms"].get("demonstrator_version")
    return json.loads(paths["failed"].read_text()).get("demonstrator_version")
