"""The whole export: written into a hidden ``.<out>.partial`` folder beside ``out``, episode by episode (an
interrupted export resumes there), then renamed onto ``out``; an ``out`` that holds this export of the same demos is
left as it is."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

from tqdm import tqdm

from sam2act_ms.utils.cli import InputError
from tasks.lerobot_dataset.episodes import Renderers, export_episode
from tasks.lerobot_dataset.layout import PROGRESS_DIR
from tasks.lerobot_dataset.metadata import write_metadata
from tasks.lerobot_dataset.plan import Plan, plan_export


def resume(root: Path, plan: Plan) -> dict[int, dict]:
    """The commit records of an interrupted export of the same plan in ``root`` ({episode_index: record}); a
    partial folder of another plan (other demos, another stride) is deleted: the export starts over."""
    if not root.exists():
        return {}
    expected = {s.index: {"source": s.identity(), "length": s.length, "stride": plan.stride} for s in plan.sources}
    records = {}
    for path in sorted((root / PROGRESS_DIR).glob("episode_*.json")):
        record = json.loads(path.read_text())
        index = int(path.stem.split("_")[1])
        if {k: record.get(k) for k in ("source", "length", "stride")} != expected.get(index):
            shutil.rmtree(root)
            return {}
        records[index] = record
    return records


def export(demos: str | Path, out: str | Path, tasks: list[str] | None = None, stride: int | None = None) -> dict:
    """Export (or finish exporting) the demos under ``demos`` into ``out`` -> its ``info.json``."""
    demos, out = Path(demos), Path(out)
    plan = plan_export(demos, tasks, stride)
    identities = [s.identity() for s in plan.sources]
    if (out / "meta/info.json").exists():
        info = json.loads((out / "meta/info.json").read_text())
        block = info.get("sam2act_ms", {})
        if block.get("sources") == identities and block.get("stride") == plan.stride:
            return info
        raise InputError(f"out={str(out)!r} holds a LeRobot export of other demos; remove it or name another")
    if out.exists() and any(out.iterdir()):
        raise InputError(f"out={str(out)!r} is a folder that is not empty; name a new one")
    root = out.parent / f".{out.name}.partial"
    instructions = list(dict.fromkeys(s.instruction for s in plan.sources))
    done = resume(root, plan)
    renderers = Renderers()
    records = []
    try:
        for source in tqdm(plan.sources, desc="export", unit="episode"):
            record = done.get(source.index)
            if record is None:
                record = export_episode(root, plan, source, instructions.index(source.instruction), renderers)
            records.append(record)
    finally:
        renderers.close()
    info = write_metadata(root, plan, instructions, records, demos)
    shutil.rmtree(root / PROGRESS_DIR)
    for stray in root.rglob(".*.tmp"):  # temp files of a run that was killed mid-write
        stray.unlink()
    if out.exists():
        out.rmdir()  # empty, checked above
    root.rename(out)
    return info
