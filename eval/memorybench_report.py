"""The MemoryBench table as Markdown beside the paper's numbers, in the README between its markers, and the
learning curves of its rows as a picture."""
from __future__ import annotations

from pathlib import Path

from eval.memorybench_rows import BASELINE, POLICIES
from sam2act_ms.utils.io import write_figure_png
from sam2act_ms.utils.provenance import short_commit

NAMES = {"sam2act": "SAM2Act", "sam2act_plus": "SAM2Act+", BASELINE: "random pose"}
PAPER = {  # SAM2Act paper, Table 3 (MemoryBench success, %)
    "ReopenDrawer-v1": {"sam2act": 48, "sam2act_plus": 84},
    "PutBlockBack-v1": {"sam2act": 35, "sam2act_plus": 100},
    "RearrangeBlock-v1": {"sam2act": 82, "sam2act_plus": 99},
}
README_MARKERS = ("<!-- memorybench-table:start -->", "<!-- memorybench-table:end -->")


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.0f}"


def markdown(table: dict, stale: dict[tuple[str, str], list[str]] | None = None) -> str:
    lines = ["| task | policy | success % (paper) | per variation % | closed-loop decision % (right / wrong / "
             "never) | open-loop memory decision % (chance) | open-loop median cm | training steps, minutes | "
             "commit |",
             "|---|---|---|---|---|---|---|---|---|"]
    for task, rows in table.items():
        for policy, row in rows.items():
            paper = PAPER.get(task, {}).get(policy, "–")
            per = ", ".join(f"{v}: {_pct(s)}" for v, s in row["per_variation"].items())
            ol = row["open_loop"] or {}
            chance = _pct(ol.get("memory_chance"))
            train = row["training"] or {}
            minutes = f"{train['seconds'] / 60:.0f}" if train.get("seconds") else "–"
            name = NAMES[policy]
            successes = round(row["success"] * row["episodes"])
            d = row.get("closed_loop_decision")
            closed = "– (not recorded)" if d is None else (f"{_pct(d['accuracy'])} ({d['right']} / {d['wrong']} / "
                                                           f"{d['never_reached']})")
            lines.append(f"| {task} | {name} | **{_pct(row['success'])}** ({successes}/{row['episodes']}) "
                         f"({paper}) | {per} | {closed} | {_pct(row['memory_decision'])} "
                         f"({chance}) | {ol.get('fine_cm_median', '–')} | {train.get('steps', '–')}, {minutes} | "
                         f"{short_commit(row.get('provenance'))}"
                         f"{' (stale)' if (task, policy) in (stale or {}) else ''} |")
    return "\n".join(lines) + "\n"


def learning_curves(table: dict) -> tuple[dict[str, dict[str, list[list]]], list[str]]:
    """({task: {stage: [[step, {metric: value}], ...]}} of the tasks whose trained rows all have their curves,
    [the other tasks]: a row written before the curves were recorded has none)."""
    curves: dict[str, dict[str, list[list]]] = {}
    missing: list[str] = []
    for task, rows in table.items():
        trainings = {stage: (rows.get(policy) or {}).get("training") for policy, stage in POLICIES.items()}
        if any(t is not None and "curve" not in t for t in trainings.values()):
            missing.append(task)
        elif any((t or {}).get("curve") for t in trainings.values()):
            curves[task] = {stage: (t or {}).get("curve", []) for stage, t in trainings.items()}
    return curves, missing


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
    write_figure_png(fig, path, dpi=90)

