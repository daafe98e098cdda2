"""The published Colosseum result, ``python -m eval.colosseum results=<eval out> out=<file>.json``: the table of
``eval.colosseum_table`` beside the paper's numbers and the random-pose baseline, with its provenance.

The paper's arithmetic is another than ours (``eval.colosseum_table``), as far as its tables let one check
(``eval.colosseum_paper``): the factor changes that follow from its appendix table are the relative change of the
task-mean success, ``100 * (mean SR_factor - mean SR_none) / mean SR_none`` over the tasks where the factor
applies, and its "Average" (SAM2Act's -4.3 %) is the mean over its 13 columns, the 12 factors it has and ``all``.
The result reports ours both ways (``change_of_task_means``), so that the comparison with the paper is like with
like.

``write_result`` writes three files, each atomically: ``out`` (e.g. ``results/colosseum_cpu.json``)::

    {"tasks": [suite order], "success": {task: {setting: rate}}, "episodes": {task: {setting: N}},
     "factor_change": {setting: % | null}, "overall_change": % | null, "none_mean": rate, "commit": str | null,
     "minutes": {"demos": m, "train": m, "eval": m}, "random_none": {task: rate},
     "change_of_task_means": {"factor_change": {setting: %}, "average_change": %},
     "paper": {"no_variations": {task: %}, "factor_change": {"sam2act" | "rvt2": {setting: %}},
               "average_change": {...}, "sam2act_these_tasks": {setting: %}},
     "curves": {task: [[step, {metric: value}], ...]},
     "provenance": {"checkpoint", "weights", "code", "machine", "test_seeds"}}

(``factor_change``: every setting but ``none`` in the results, ``all`` included, by our convention; ``null``: no
task with a non-zero baseline), the ``.md`` beside it (the table, then per task our ``none`` beside the paper's "No
Variations" and the random-pose baseline, then per setting our change beside the paper's SAM2Act and RVT-2) and
the ``.png`` beside it (that comparison as bars). It refuses a result of a factor that does not apply to its task, a
task and setting with no episodes, and settings evaluated from different checkpoints. ``curves`` are the
in-training open-loop metrics of every task on its held-out demos, as the published weights record them
(``eval.publish``; {} without ``weights``, as for a trainer checkpoint); with them the ``.md`` gives each task's last point and
``<out stem>_curves.png`` draws them.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping

from eval import colosseum_paper as paper
from eval.colosseum_table import (check_applicable, colosseum_table, markdown, overall_change_pct, read_eval_reports,
                                  suite_order)
from eval.records import require_results_version
from sam2act_ms.utils.cli import InputError, MissingInputError
from sam2act_ms.utils.io import read_json

MINUTES_PHASES: tuple[str, ...] = ("demos", "train", "eval")
"""The phases whose minutes the result records (``minutes``)."""


def episode_counts(reports: Mapping[str, dict]) -> dict[str, dict[str, int]]:
    """``{task: {setting: episodes}}`` of ``read_eval_reports``' reports; :class:`InputError` for a task and
    setting evaluated on no episode."""
    counts: dict[str, dict[str, int]] = {}
    for setting, report in reports.items():
        for task, summary in report["tasks"].items():
            n = summary["episodes"]
            if isinstance(n, bool) or not isinstance(n, int) or n < 1:
                raise InputError(f"{task} under {setting!r} has {n!r} episodes; a result needs at least 1")
            counts.setdefault(task, {})[setting] = n
    return counts


def check_one_checkpoint(reports: Mapping[str, dict]) -> dict:
    """The checkpoint every setting of ``reports`` was evaluated from; :class:`InputError` when they differ (an
    evaluation left over from another policy, e.g. before a retraining)."""
    by: dict[str, list[str]] = {}
    for setting, report in reports.items():
        by.setdefault(json.dumps(report.get("checkpoint"), sort_keys=True), []).append(setting)
    if len(by) > 1:
        raise InputError("the settings were evaluated from different checkpoints: "
                         + "; ".join(f"{', '.join(settings)}: {key}" for key, settings in by.items())
                         + "; evaluate them all from one")
    return next(iter(reports.values())).get("checkpoint") or {}


def change_of_task_means(rates: Mapping[str, Mapping[str, float]], setting: str) -> float:
    """The paper's per-factor number: ``100 * (mean SR_setting - mean SR_none) / mean SR_none`` over the tasks of
    ``rates`` (``{task: {setting: rate}}``, any scale) that have ``setting``; nan when none has it or their mean
    baseline is 0."""
    tasks = [t for t, per_task in rates.items() if per_task.get(setting) is not None]
    if not tasks:
        return math.nan
    base = sum(rates[t]["none"] for t in tasks) / len(tasks)
    if base <= 0:
        return math.nan
    return 100.0 * (sum(rates[t][setting] for t in tasks) / len(tasks) - base) / base


def _number(value: float, digits: int = 4) -> float | None:
    return None if value is None or math.isnan(value) else round(value, digits)


def _mean_over_paper_columns(changes: Mapping[str, float | None]) -> float | None:
    values = [changes[c] for c in paper.COLUMNS if changes.get(c) is not None]
    return round(sum(values) / len(values), 2) if values else None


def paper_block(tasks: list[str]) -> dict:
    """The paper's numbers beside ours: SAM2Act's "No Variations" % of each of ``tasks`` (None: not a paper task),
    the per-factor table of SAM2Act and RVT-2, and the paper's SAM2Act on ``tasks`` alone by its own arithmetic
    (the change of the task means of its appendix table)."""
    appendix = {t: paper.paper_success(t) for t in tasks}
    known = {t: rates for t, rates in appendix.items() if rates is not None}
    return {"source": "SAM2Act paper: appendix table 'Full Results of SAM2Act for Various Perturbations on The "
                      "Colosseum' (no_variations, sam2act_these_tasks) and main-text table 'The Colosseum results' "
                      "(factor_change, average_change)",
            "no_variations": {t: (rates or {}).get("none") for t, rates in appendix.items()},
            "factor_change": paper.FACTOR_CHANGE, "average_change": paper.AVERAGE_CHANGE,
            "sam2act_these_tasks": {c: _number(change_of_task_means(known, c)) for c in paper.COLUMNS}}


def random_rates(root: str | Path | None, tasks: list[str]) -> dict[str, float]:
    """``{task: rate}`` of the random-pose baseline's ``<root>/none/results.json`` (``python -m eval checkpoint=random
    out=root``) for those of ``tasks`` it has; {} without ``root``."""
    if root is None:
        return {}
    path = Path(root) / "none" / "results.json"
    if not path.is_file():
        raise MissingInputError(f"random={str(root)!r}: no none/results.json; run `python -m eval "
                                f"checkpoint=random tasks=... out={root}` first")
    report = read_json(path)
    require_results_version(report, path)
    try:
        checkpoint, setting, summaries = report["checkpoint"]["path"], report["setting"], report["tasks"]
    except (KeyError, TypeError) as e:
        raise InputError(f"{path} is not a results.json of `python -m eval` (no {e})") from e
    if checkpoint != "random" or setting != "none":
        raise InputError(f"random={str(root)!r}: {path} is {checkpoint!r} under {setting!r}, not the random-pose "
                         "baseline under 'none'")
    episode_counts({setting: report})
    return {t: summaries[t]["success_rate"] for t in tasks if t in summaries}


def _published_record(checkpoint: dict, weights: str | Path | None) -> tuple[dict | None, dict | None]:
    """(the JSON record, {"path", "sha256", ...}) of the published ``weights`` that were evaluated (``python -m
    eval`` records their sha256 in ``checkpoint``, not their path); (None, None) without ``weights``.
    :class:`InputError` when ``weights`` is not published weights or not what was evaluated (another sha256)."""
    if weights is None:
        return None, None
    path = Path(weights)
    if path.suffix != ".safetensors" or not path.with_suffix(".json").is_file():
        raise InputError(f"weights={str(weights)!r}: not published weights (a .safetensors file with its .json "
                         f"record beside it)")
    record = read_json(path.with_suffix(".json"))
    evaluated = checkpoint.get("sha256")
    if evaluated is not None and record.get("sha256") != evaluated:
        raise InputError(f"weights={str(path)!r} has sha256 {record.get('sha256')}, but the evaluations ran "
                         f"{evaluated}: name the weights that were evaluated")
    return record, {"path": str(path), "sha256": record.get("sha256"), "step": record.get("step"),
                    "train_seconds": record.get("train_seconds")}


def colosseum_result(reports: Mapping[str, dict], random: Mapping[str, float] | None = None,
                     minutes: Mapping[str, float] | None = None, weights: str | Path | None = None) -> dict:
    """The published result (its JSON, see the module docstring) of ``read_eval_reports``' reports,
    after the checks: the factors apply to their tasks, every task and setting has episodes, one checkpoint."""
    from sam2act_ms.utils.provenance import code_state, machine
    from tasks.perturbations.factors import NONE

    counts = episode_counts(reports)
    checkpoint = check_one_checkpoint(reports)
    rates = {task: {s: reports[s]["tasks"][task]["success_rate"] for s in per_task}
             for task, per_task in counts.items()}
    check_applicable(rates)
    rows = colosseum_table(rates)
    tasks = suite_order(list(rates))
    factor_change = {r.setting: _number(r.mean_change_pct) for r in rows if r.setting != NONE}
    of_means = {r.setting: _number(change_of_task_means(rates, r.setting)) for r in rows if r.setting != NONE}
    record, weights = _published_record(checkpoint, weights)
    trained = ((record or {}).get("code") or {}).get("training")
    writing = code_state()
    seeds = sorted({e["seed"] for report in reports.values() for episodes in report.get("episodes", {}).values()
                    for e in episodes if isinstance(e, dict) and "seed" in e})
    return {
        "tasks": tasks,
        "success": {t: {s: rates[t][s] for s in _settings_order(rates[t])} for t in tasks},
        "episodes": {t: {s: counts[t][s] for s in _settings_order(counts[t])} for t in tasks},
        "factor_change": factor_change,
        "overall_change": _number(overall_change_pct(rows)),
        "none_mean": round(sum(rates[t][NONE] for t in tasks) / len(tasks), 4),
        "commit": (trained or writing).get("commit"),
        "minutes": {p: (None if minutes is None else round(minutes[p], 1)) for p in MINUTES_PHASES},
        "random_none": {t: random[t] for t in tasks if t in (random or {})},
        "change_of_task_means": {"factor_change": of_means, "average_change": _mean_over_paper_columns(of_means)},
        "paper": paper_block(tasks),
        "curves": {t: (record or {}).get("curves", {})[t] for t in tasks if t in (record or {}).get("curves", {})},
        "provenance": {"checkpoint": checkpoint, "weights": weights,
                       "code": {"training": trained, "writing": writing,
                                "commit_is_of": "training" if trained else "writing"},
                       "machine": machine(), "test_seeds": [seeds[0], seeds[-1]] if seeds else None},
    }


def _settings_order(per_task: Mapping[str, Any]) -> list[str]:
    from tasks.perturbations.factors import SETTINGS

    return [s for s in SETTINGS if s in per_task]


def _pct(value: float | None, signed: bool = True) -> str:
    if value is None:
        return "–"
    return f"{value:+.1f}" if signed else f"{value:.1f}"


def result_markdown(result: dict) -> str:
    """The result's Markdown: :func:`markdown`'s table, our ``none`` per task beside the
    paper's and the random-pose baseline's, and per setting our change beside the paper's."""
    from tasks.perturbations.factors import NONE

    tasks = result["tasks"]
    table = markdown(colosseum_table(result["success"]), tasks)
    lines = [table, "", "Unperturbed (`none`), success %: ours on the test seeds beside the paper's SAM2Act (\"No "
             "Variations\") and the random-pose baseline.", "",
             "| task | ours (episodes) | paper SAM2Act | random pose |", "|---|---|---|---|"]
    for task in tasks:
        ours = 100 * result["success"][task][NONE]
        random = result["random_none"].get(task)
        lines.append(f"| {task} | {ours:.1f} ({result['episodes'][task][NONE]}) | "
                     f"{_pct(result['paper']['no_variations'].get(task), False)} | "
                     f"{'–' if random is None else f'{100 * random:.1f}'} |")
    lines.append(f"| **mean** | {100 * result['none_mean']:.1f} | | |")
    of_means = result["change_of_task_means"]["factor_change"]
    sam2act, rvt2 = paper.FACTOR_CHANGE["sam2act"], paper.FACTOR_CHANGE["rvt2"]
    these = result["paper"]["sam2act_these_tasks"]
    lines += ["", "Task-average change % against `none`: ours by our convention (mean of the per-task changes) and "
              "by the paper's (change of the task-mean success), the paper's SAM2Act and RVT-2 (its 20 tasks), and "
              "the paper's SAM2Act on these tasks by its arithmetic (its appendix table).", "",
              "| setting | ours | ours, change of task means | SAM2Act (paper) | RVT-2 (paper) | "
              "SAM2Act (paper), these tasks |", "|---|---|---|---|---|---|"]
    for setting, change in result["factor_change"].items():
        lines.append(f"| {setting} | {_pct(change)} | {_pct(of_means.get(setting))} | "
                     f"{_pct(sam2act.get(setting))} | {_pct(rvt2.get(setting))} | {_pct(these.get(setting))} |")
    lines.append(f"| average of the paper's 13 columns | {_pct(_mean_over_paper_columns(result['factor_change']))} "
                 f"| {_pct(result['change_of_task_means']['average_change'])} | "
                 f"{_pct(paper.AVERAGE_CHANGE['sam2act'])} | {_pct(paper.AVERAGE_CHANGE['rvt2'])} | "
                 f"{_pct(_mean_over_paper_columns(these))} |")
    if result["curves"]:
        lines += ["", "In-training validation (open loop, on each task's held-out demos) at the last step: the fine "
                  "branch's median position error, the share of keyframes within 2 cm, the gripper state's accuracy "
                  "(the whole curves: the `_curves.png` beside this file).", "",
                  "| task | step | median error, cm | within 2 cm | gripper |", "|---|---|---|---|---|"]
        for task, points in result["curves"].items():
            step, last = points[-1]
            lines.append(f"| {task} | {step} | {_metric(last, 'fine_cm_median', 1)} | "
                         f"{_metric(last, 'within_2cm', 100)} % | {_metric(last, 'gripper_acc', 100)} % |")
    minutes = result["minutes"]
    spent = ", ".join(f"{p} {'–' if minutes[p] is None else f'{minutes[p]:.0f}'} min" for p in MINUTES_PHASES)
    commit = result["commit"][:7] if result["commit"] else "–"
    training = ((result.get("provenance") or {}).get("code") or {}).get("training") or {}
    tree = " (the training tree had uncommitted or untracked files)" if training.get("dirty") else ""
    lines += ["", f"Policy trained at commit {commit}{tree}; {spent}."]
    return "\n".join(lines) + "\n"


README_MARKERS = ("<!-- colosseum-table:start -->", "<!-- colosseum-table:end -->")


def readme_table(result: dict) -> str:
    """The README's short form of the result: per task our unperturbed success beside the paper's "No Variations",
    the mean and the worst of its factors, ``all`` and the random-pose baseline (success %), then the average
    change over the paper's 13 columns beside the paper's SAM2Act and RVT-2. ``python -m eval.colosseum readme=``
    writes it between ``README_MARKERS``."""
    from tasks.perturbations.factors import ALL, NONE

    lines = ["| task | none % (paper) | factors: mean % | worst factor % | `all` % | random pose % |",
             "|---|---|---|---|---|---|"]
    columns: dict[str, list[float]] = {"none": [], "factors": [], "all": []}
    for task in result["tasks"]:
        rates = result["success"][task]
        factors = {s: r for s, r in rates.items() if s not in (NONE, ALL)}
        factor_mean = sum(factors.values()) / len(factors) if factors else None
        worst = min(factors, key=factors.get) if factors else None
        random = result["random_none"].get(task)
        columns["none"].append(rates[NONE])
        columns["factors"] += [] if factor_mean is None else [factor_mean]
        columns["all"] += [rates[ALL]] if ALL in rates else []
        lines.append(f"| {task.removesuffix('-v1')} | {100 * rates[NONE]:.0f} "
                     f"({_pct(result['paper']['no_variations'].get(task), False)}) | "
                     f"{'–' if factor_mean is None else f'{100 * factor_mean:.0f}'} | "
                     f"{'–' if worst is None else f'{worst} {100 * factors[worst]:.0f}'} | "
                     f"{f'{100 * rates[ALL]:.0f}' if ALL in rates else '–'} | "
                     f"{'–' if random is None else f'{100 * random:.0f}'} |")
    means = {k: (f"{100 * sum(v) / len(v):.0f}" if v else "–") for k, v in columns.items()}
    paper_none = [result["paper"]["no_variations"].get(t) for t in result["tasks"]]
    paper_mean = (f"{sum(paper_none) / len(paper_none):.1f}" if paper_none and None not in paper_none else "–")
    lines.append(f"| **mean** | **{means['none']}** ({paper_mean}) | {means['factors']} | | {means['all']} | |")
    lines += ["", f"Average change under perturbation (the paper's 13 columns, its 12 factors and `all`; the mean of the "
                  f"per-task changes): "
                  f"ours {_pct(_mean_over_paper_columns(result['factor_change']))} %, the paper's SAM2Act "
                  f"{_pct(paper.AVERAGE_CHANGE['sam2act'])} % and RVT-2 {_pct(paper.AVERAGE_CHANGE['rvt2'])} % "
                  f"(its 20 tasks)."]
    return "\n".join(lines) + "\n"


def _metric(values: Mapping[str, float], name: str, scale: float) -> str:
    value = values.get(name)
    return "–" if value is None else f"{scale * value:.1f}"


CURVE_PANELS = (("fine_cm_median", "median position error, cm", None), ("within_2cm", "keyframes within 2 cm", (0, 1.05)),
                ("gripper_acc", "gripper state accuracy", (0, 1.05)))
"""The panels of the learning-curve picture: (metric, axis label, y range)."""


def plot_curves(curves: Mapping[str, list[list]], path: str | Path) -> None:
    """The in-training open-loop metrics over the training steps, one panel per ``CURVE_PANELS`` metric and one
    line per task."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sam2act_ms.utils.io import write_figure_png

    fig, axes = plt.subplots(1, len(CURVE_PANELS), figsize=(5 * len(CURVE_PANELS), 3.8))
    for ax, (metric, label, limits) in zip(axes, CURVE_PANELS):
        for task, points in curves.items():
            ax.plot([step for step, _ in points], [v.get(metric) for _, v in points], marker="o", markersize=3,
                    label=task.removesuffix("-v1"))
        ax.set(xlabel="training step", ylabel=label, ylim=limits)
    axes[-1].legend(fontsize=7)
    fig.suptitle("In-training validation on held-out demos (open loop), per task", fontsize=9)
    write_figure_png(fig, path, dpi=90)


def plot_factor_change(result: dict, path: str | Path, clip: float = 120.0) -> None:
    """The paper's per-factor comparison as bars: per setting (the factors, then ``all``), ours both ways, the
    paper's SAM2Act and RVT-2; bars beyond +-``clip`` % are cut there and labelled with their value."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sam2act_ms.utils.io import write_figure_png

    settings = list(result["factor_change"])
    series = [("ours (mean of per-task changes)", result["factor_change"], "#1f77b4"),
              ("ours (change of task means)", result["change_of_task_means"]["factor_change"], "#9ecae1"),
              ("SAM2Act (paper)", paper.FACTOR_CHANGE["sam2act"], "#d62728"),
              ("RVT-2 (paper)", paper.FACTOR_CHANGE["rvt2"], "#7f7f7f")]
    width = 0.8 / len(series)
    fig, ax = plt.subplots(figsize=(max(8.0, 0.75 * len(settings) + 2), 4.6))
    for i, (label, values, color) in enumerate(series):
        xs = [k + (i - (len(series) - 1) / 2) * width for k, s in enumerate(settings) if values.get(s) is not None]
        ys = [values[s] for s in settings if values.get(s) is not None]
        ax.bar(xs, [max(-clip, min(clip, y)) for y in ys], width, label=label, color=color)
        for x, y in zip(xs, ys):
            if abs(y) > clip:
                ax.annotate(f"{y:+.0f}", (x, math.copysign(clip, y)), ha="center", fontsize=6,
                            va="bottom" if y > 0 else "top")
    ax.axhline(0, color="black", linewidth=0.6)
    ax.set_xticks(range(len(settings)), [s.replace("_", "\n") for s in settings], fontsize=7)
    ax.set_ylim(-clip * 1.08, clip * 1.08)
    ax.set_ylabel("task-average success change %")
    ax.set_title(f"The Colosseum: change against no perturbation ({len(result['tasks'])} tasks; the paper: 20)",
                 fontsize=9)
    ax.legend(fontsize=7, ncol=len(series), loc="upper center", bbox_to_anchor=(0.5, -0.16), frameon=False)
    write_figure_png(fig, path, dpi=110)


def write_result(root: str | Path, out: str | Path, random_root: str | Path | None = None,
                 minutes: Mapping[str, float] | None = None, weights: str | Path | None = None) -> dict:
    """Read the evaluations under ``root`` (and the random baseline's under ``random_root``), then write
    ``out`` (``*.json``) and the ``.md`` and ``.png`` beside it, each atomically -> the result."""
    from sam2act_ms.utils.io import write_bytes_atomic, write_json_atomic

    reports = read_eval_reports(root)
    tasks = suite_order(sorted({task for report in reports.values() for task in report["tasks"]}))
    result = colosseum_result(reports, random_rates(random_root, tasks), minutes, weights)
    out = Path(out)
    write_json_atomic(out, result)
    write_bytes_atomic(out.with_suffix(".md"), result_markdown(result).encode())
    plot_factor_change(result, out.with_suffix(".png"))
    if result["curves"]:
        plot_curves(result["curves"], out.with_name(f"{out.stem}_curves.png"))
    return result

