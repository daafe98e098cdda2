"""The published MemoryBench table: SAM2Act and SAM2Act+ side by side, per task, from ``make reproduce``'s runs.

    python -m eval.memorybench --runs runs/memorybench --out results/memorybench_cpu

Reads, per task folder ``<runs>/<task>/`` (written by ``scripts/reproduce_task.sh``): ``eval_<policy>/none/
results.json`` (closed loop, ``python -m eval``), ``offline_<policy>/offline.json`` (open loop, ``eval.offline``)
and ``stage1/summary.json`` / ``stage2/summary.json`` (training), for the policies ``sam2act`` and ``sam2act_plus``.
Writes ``<out>.json``::

    {"<task id>": {"sam2act": {"success": 0.0-1.0, "memory_decision": 0.0-1.0, "episodes": N, "per_variation": {..},
                               "subgoals": {name: share of episodes}, "open_loop": {..}, "training": {..}},
                   "sam2act_plus": {...}}, ...}

``<out>.md``: the same as a table beside the paper's numbers, and ``<out>_curves.png``: the in-training open-loop
metrics (``run.eval_every`` on the validation demos) of both stages, per task. A task whose runs are missing is
left out.
"""
from __future__ import annotations

import io
import json
import sys
from pathlib import Path

from sam2act_ms.utils.cli import InputError, input_errors, make_parser
from sam2act_ms.utils.io import write_bytes_atomic, write_json_atomic

POLICIES = {"sam2act": "stage1", "sam2act_plus": "stage2"}
PAPER = {  # SAM2Act paper, Table 3 (MemoryBench success, %)
    "ReopenDrawer-v1": {"sam2act": 48, "sam2act_plus": 84},
    "PutBlockBack-v1": {"sam2act": 35, "sam2act_plus": 100},
    "RearrangeBlock-v1": {"sam2act": 82, "sam2act_plus": 99},
}


def _read(path: Path) -> dict | None:
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except ValueError as e:
        raise InputError(f"{path} is not JSON ({e})") from e


def policy_row(task_dir: Path, task: str, policy: str) -> dict | None:
    """One policy's numbers on one task, or None when its closed-loop results are missing."""
    closed = _read(task_dir / f"eval_{policy}" / "none" / "results.json")
    if closed is None or task not in closed.get("tasks", {}):
        return None
    summary, episodes = closed["tasks"][task], closed["episodes"][task]
    subgoals: dict[str, float] = {}
    for name in episodes[0]["subgoals"] if episodes else []:
        if name not in ("success",):
            subgoals[name] = round(sum(bool(e["subgoals"].get(name)) for e in episodes) / len(episodes), 4)
    row = {"success": summary["success_rate"], "episodes": summary["episodes"],
           "per_variation": summary["per_variation"], "subgoals": subgoals,
           "memory_decision": None, "open_loop": None, "training": None}
    offline = _read(task_dir / f"offline_{policy}" / "offline.json")
    if offline is not None and task in offline.get("tasks", {}):
        r = offline["tasks"][task]
        memory = r["memory_decision"]
        row["memory_decision"] = memory["accuracy"]
        row["open_loop"] = {"episodes": r["episodes"], "memory_decisions": memory["count"],
                            "memory_chance": memory["chance"],
                            "fine_cm_median": (r["overall"]["fine_cm"] or {}).get("median"),
                            "within_2cm": (r["overall"]["fine_cm"] or {}).get("within_2cm"),
                            "gripper_acc": r["overall"]["gripper_acc"]}
    train = _read(task_dir / POLICIES[policy] / "summary.json")
    if train is not None:
        row["training"] = {k: train.get(k) for k in ("steps", "seconds", "steps_per_second")}
    return row


def collect(runs: Path) -> dict:
    if not runs.is_dir():
        raise InputError(f"--runs {runs} is not a folder; run `make reproduce` (or scripts/reproduce_task.sh) first")
    table: dict[str, dict] = {}
    for task_dir in sorted(p for p in runs.iterdir() if p.is_dir()):
        rows = {policy: policy_row(task_dir, task_dir.name, policy) for policy in POLICIES}
        if any(rows.values()):
            table[task_dir.name] = {policy: row for policy, row in rows.items() if row is not None}
    if not table:
        raise InputError(f"--runs {runs} holds no task with closed-loop results (<task>/eval_<policy>/none/)")
    return table


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.0f}"


def markdown(table: dict) -> str:
    lines = ["| task | policy | success % (paper) | per variation % | memory decision % (chance) | "
             "open-loop median cm | training steps, minutes |", "|---|---|---|---|---|---|---|"]
    for task, rows in table.items():
        for policy, row in rows.items():
            paper = PAPER.get(task, {}).get(policy)
            per = ", ".join(f"{v}: {_pct(s)}" for v, s in row["per_variation"].items())
            ol = row["open_loop"] or {}
            chance = _pct(ol.get("memory_chance"))
            train = row["training"] or {}
            minutes = f"{train['seconds'] / 60:.0f}" if train.get("seconds") else "–"
            name = "SAM2Act+" if policy == "sam2act_plus" else "SAM2Act"
            successes = round(row["success"] * row["episodes"])
            lines.append(f"| {task} | {name} | **{_pct(row['success'])}** ({successes}/{row['episodes']}) "
                         f"({paper if paper is not None else '–'}) | {per} | {_pct(row['memory_decision'])} "
                         f"({chance}) | {ol.get('fine_cm_median', '–')} | {train.get('steps', '–')}, {minutes} |")
    return "\n".join(lines) + "\n"


def learning_curves(runs: Path, tasks: list[str]) -> dict[str, dict[str, list[tuple[int, dict]]]]:
    """{task: {stage: [(step, {metric: value})]}} from the ``eval/<task>/...`` lines of each run's metrics.jsonl."""
    curves: dict[str, dict[str, list[tuple[int, dict]]]] = {}
    for task in tasks:
        for stage in POLICIES.values():
            path = runs / task / stage / "metrics.jsonl"
            if not path.is_file():
                continue
            points = []
            for line in path.read_text().splitlines():
                record = json.loads(line)
                prefix = f"eval/{task}/"
                values = {k[len(prefix):]: v for k, v in record.items() if k.startswith(prefix)}
                if values:
                    points.append((int(record["step"]), values))
            curves.setdefault(task, {})[stage] = points
    return curves


def plot_curves(curves: dict, path: Path) -> None:
    """One row per task: the fine prediction's median error (cm) and the memory-decision accuracy over the
    training steps of stage 1 (SAM2Act) and stage 2 (SAM2Act+, its steps after stage 1's)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(curves), 2, figsize=(9, 2.8 * len(curves)), squeeze=False)
    for row, (task, stages) in enumerate(curves.items()):
        offset = 0
        for stage, points in stages.items():
            if not points:
                continue
            steps = [offset + s for s, _ in points]
            label = "SAM2Act (stage 1)" if stage == "stage1" else "SAM2Act+ (stage 2)"
            for col, metric in enumerate(("fine_cm_median", "memory_decision")):
                axes[row, col].plot(steps, [v.get(metric) for _, v in points], marker="o", label=label)
            offset = steps[-1]
        axes[row, 0].set(title=f"{task}: median position error", xlabel="training step", ylabel="cm")
        axes[row, 1].set(title=f"{task}: memory decision", xlabel="training step", ylabel="accuracy", ylim=(0, 1.05))
        axes[row, 1].legend(fontsize=8)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("eval.memorybench", __doc__)
    parser.add_argument("--runs", default="runs/memorybench", help="the per-task run folders of make reproduce")
    parser.add_argument("--out", default="results/memorybench_cpu", help="writes <out>.json and <out>.md")
    args = parser.parse_args(argv)
    with input_errors(parser):
        table = collect(Path(args.runs))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out.with_suffix(".json"), table)
    write_bytes_atomic(out.with_suffix(".md"), markdown(table).encode())
    curves = learning_curves(Path(args.runs), list(table))
    if any(points for stages in curves.values() for points in stages.values()):
        plot_curves(curves, out.with_name(out.name + "_curves.png"))
    print(markdown(table))
    return 0


if __name__ == "__main__":
    sys.exit(main())
