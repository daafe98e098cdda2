"""The Colosseum table from per-(task, setting) success rates, and the published Colosseum result.

    python -m eval.colosseum results.json      # {task: {setting: rate | {seed: success}}}
    python -m eval.colosseum runs/eval/sam2act_plus   # the <setting>/results.json that `python -m eval` wrote
    python -m eval.colosseum runs/colosseum/eval --write results/colosseum_cpu [--random runs/colosseum/random]
                             [--minutes demos=12,train=80,eval=600]
    python -m eval.colosseum --plan --tasks OpenDrawer-v1 CloseBox-v1 [--settings none light_color all]
    python -m eval.colosseum --reusable results/weights/colosseum/sam2act.safetensors --tasks ... --steps N
                             --train-episodes N

The Colosseum suite (``tasks.COLOSSEUM_TASKS``): evaluate a checkpoint trained on the unperturbed suite under each
setting (``python -m eval --checkpoint C --tasks <suite> --perturbation F --out runs/eval/colosseum``, once per
setting in ``none``, the factors and ``all``), then ``python -m eval.colosseum runs/eval/colosseum``. The table
then has the paper's shape: per task x factor success and each factor's task-average signed change. Tasks are
listed in the suite's (the paper's table's) order; a result for a factor that does not apply to its task (the
task's ``configs/colosseum/<task>.yaml``) is an error, not a silent cell.

Averaging convention (stated in docs/evaluation.md):

- Per task and factor, the signed relative change against the task's baseline:
  ``change% = 100 * (SR_factor - SR_none) / SR_none``. It is signed: a perturbation can raise success.
- A factor's average is the **mean of the per-task changes over the tasks where the factor applies** (each
  task weighs the same, whatever its baseline). Tasks whose baseline success is 0 have no relative change;
  they are left out of the average and listed in ``FactorRow.excluded``.
- The mean success of a factor is the plain mean of its success rates over the tasks where it applies.
- The overall number is the mean of the 14 factors' average changes, each factor counted once (``none`` and
  ``all`` are not part of it).

The paper's arithmetic is another, as far as its tables let one check (``eval.colosseum_paper``): the factor
changes that follow from its appendix table are the relative change of the task-mean success,
``100 * (mean SR_factor - mean SR_none) / mean SR_none`` over the tasks where the factor applies, and its
"Average" (SAM2Act's -4.3 %) is the mean over its 13 columns, the 12 factors it has and ``all``.
``--write`` reports ours both ways (``change_of_task_means``), so that the comparison with the paper is like with
like.

A setting missing from a task's results means the factor does not apply there (never a silent baseline).

``--write PREFIX`` writes the published result, all three files atomically: ``PREFIX.json``::

    {"tasks": [suite order], "success": {task: {setting: rate}}, "episodes": {task: {setting: N}},
     "factor_change": {setting: % | null}, "overall_change": % | null, "none_mean": rate, "commit": str | null,
     "minutes": {"demos": m, "train": m, "eval": m}, "random_none": {task: rate},
     "change_of_task_means": {"factor_change": {setting: %}, "average_change": %},
     "paper": {"no_variations": {task: %}, "factor_change": {"sam2act" | "rvt2": {setting: %}},
               "average_change": {...}, "sam2act_these_tasks": {setting: %}},
     "provenance": {"checkpoint", "weights", "code", "machine", "test_seeds"}}

(``factor_change``: every setting but ``none`` in the results, ``all`` included, by the convention above;
``null``: no task with a non-zero baseline), ``PREFIX.md`` (the table, then per task our ``none`` beside the
paper's "No Variations" and the random-pose baseline, then per setting our change beside the paper's SAM2Act and
RVT-2) and ``PREFIX.png`` (that comparison as bars). It refuses a result of a factor that does not apply to its
task, a task and setting with no episodes, and settings evaluated from different checkpoints.

``--plan`` prints the evaluations ``scripts/colosseum.sh`` runs: one line per setting, ``<setting> <task> ...``,
the tasks it applies to. ``--reusable WEIGHTS`` answers (exit status 0 or 1, and why on stdout) whether published
weights were trained on ``--tasks`` for ``--steps`` on ``--train-episodes`` demos per task by the code checked out
now (the same git commit, neither work tree differing from it).
"""
from __future__ import annotations

import json
import math
import numbers
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from eval import colosseum_paper as paper
from sam2act_ms.data.task_ids import COLOSSEUM_TASKS
from sam2act_ms.utils.cli import InputError, MissingInputError, input_errors, make_parser

# The factor names come from tasks.perturbations.factors, imported where they are used: importing anything under
# tasks/ registers the tasks with ManiSkill (seconds), which --help and a bad argument need not wait for.

@dataclass(frozen=True)
class FactorRow:
    setting: str
    success: dict[str, float]
    """task -> success rate, for the tasks where the setting applies"""
    change_pct: dict[str, float]
    """task -> signed % change against that task's ``none`` (tasks with a zero baseline are absent)"""
    mean_success: float
    mean_change_pct: float
    """mean of ``change_pct`` over its tasks (nan when there are none)"""
    excluded: tuple[str, ...]
    """tasks where the setting applies but the baseline success is 0, so no relative change exists"""


def success_rate(value) -> float:
    """A rate in [0, 1], or the fraction of true values of a {seed: success} mapping."""
    if isinstance(value, Mapping):
        if not value:
            raise InputError("an empty {seed: success} mapping has no success rate")
        value = sum(bool(v) for v in value.values()) / len(value)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"success rate {value!r} is not a number in [0, 1] or a {{seed: success}} mapping")
    rate = float(value)
    if not 0.0 <= rate <= 1.0:
        raise InputError(f"success rate {value!r} is outside [0, 1]")
    return rate


def check_applicable(results: Mapping[str, Mapping[str, object]]) -> None:
    """Raise InputError for a (task, factor) result where the task's Colosseum config says the factor does not apply
    (tasks without a config, such as ManiSkill's own, are not checked)."""
    from tasks.perturbations.config import CONFIG_DIR, config_name, load_task_config
    from tasks.perturbations.factors import FACTORS

    for task, per_task in results.items():
        if not (CONFIG_DIR / f"{config_name(task)}.yaml").is_file():
            continue
        applicable, reasons = load_task_config(task).applicability()
        wrong = sorted(s for s in per_task if s in FACTORS and s not in applicable)
        if wrong:
            raise InputError(f"{task}: results for factor(s) {wrong} that do not apply to it "
                             f"({'; '.join(f'{f}: {reasons[f]}' for f in wrong)})")


def suite_order(tasks: list[str]) -> list[str]:
    """``tasks`` with The Colosseum suite's tasks first, in the paper's table order, then the others as given."""
    return [t for t in COLOSSEUM_TASKS if t in tasks] + [t for t in tasks if t not in COLOSSEUM_TASKS]


def colosseum_table(results: Mapping[str, Mapping[str, object]]) -> list[FactorRow]:
    """One row per setting present in ``results`` (in SETTINGS order): per-task success and change vs none."""
    from tasks.perturbations.factors import NONE, SETTINGS

    rates = {task: {s: success_rate(v) for s, v in per_task.items()} for task, per_task in results.items()}
    for task, per_task in rates.items():
        unknown = sorted(set(per_task) - set(SETTINGS))
        if unknown:
            raise InputError(f"{task}: unknown setting(s) {unknown}; valid: {', '.join(SETTINGS)}")
        if NONE not in per_task:
            raise InputError(f"{task} has no '{NONE}' result: relative changes need the baseline")
    rows = []
    for setting in SETTINGS:
        success = {task: r[setting] for task, r in rates.items() if setting in r}
        if not success:
            continue
        change = {task: 100.0 * (sr - rates[task][NONE]) / rates[task][NONE]
                  for task, sr in success.items() if rates[task][NONE] > 0}
        rows.append(FactorRow(
            setting=setting,
            success=success,
            change_pct=change,
            mean_success=sum(success.values()) / len(success),
            mean_change_pct=sum(change.values()) / len(change) if change else math.nan,
            excluded=tuple(task for task in success if task not in change),
        ))
    return rows


def overall_change_pct(rows: list[FactorRow]) -> float:
    """Mean of the 14 factors' average changes (factors with no defined average are skipped)."""
    from tasks.perturbations.factors import FACTORS

    values = [r.mean_change_pct for r in rows if r.setting in FACTORS and not math.isnan(r.mean_change_pct)]
    return sum(values) / len(values) if values else math.nan


def markdown(rows: list[FactorRow], tasks: list[str]) -> str:
    """Rows: settings; per task "success (change%)"; then the mean success and the mean change."""
    from tasks.perturbations.factors import FACTORS, NONE

    def pct(value: float) -> str:
        return "n/a" if math.isnan(value) else f"{value:+.1f}%"

    lines = ["| setting | " + " | ".join(tasks) + " | mean success | mean change |",
             "|---|" + "---|" * (len(tasks) + 2)]
    for row in rows:
        cells = []
        for task in tasks:
            if task not in row.success:
                cells.append("n/a")
            elif row.setting == NONE:
                cells.append(f"{100 * row.success[task]:.1f}%")
            else:
                cells.append(f"{100 * row.success[task]:.1f}% ({pct(row.change_pct.get(task, math.nan))})")
        mean_change = "" if row.setting == NONE else pct(row.mean_change_pct)
        lines.append(f"| {row.setting} | " + " | ".join(cells) + f" | {100 * row.mean_success:.1f}% | {mean_change} |")
    lines.append(f"\nAverage change over the {len(FACTORS)} factors: {pct(overall_change_pct(rows))}")
    return "\n".join(lines)


def read_eval_reports(root: str | Path) -> dict[str, dict]:
    """``{setting: report}`` from the ``<root>/<setting>/results.json`` files of ``python -m eval --out root`` (each
    checked to be one: a ``setting``, and per task a ``success_rate`` and ``episodes``)."""
    files = sorted(Path(root).glob("*/results.json"))
    if not files:
        raise MissingInputError(f"no <setting>/results.json under {root}; run `python -m eval --out {root}` first")
    reports: dict[str, dict] = {}
    where: dict[str, Path] = {}
    for path in files:
        report = _read_json(path)
        try:
            setting = report["setting"]
            for summary in report["tasks"].values():
                summary["success_rate"], summary["episodes"]
        except (KeyError, TypeError, AttributeError) as e:
            raise InputError(f"{path} is not a results.json of `python -m eval` (no {e})") from e
        if setting in reports:
            raise InputError(f"{path} and {where[setting]} both hold setting {setting!r}; keep one of them")
        reports[setting], where[setting] = report, path
    return reports


def collect_eval_results(root: str | Path) -> dict[str, dict[str, float]]:
    """``{task: {setting: rate}}`` from the ``<root>/<setting>/results.json`` files of ``python -m eval --out root``."""
    results: dict[str, dict[str, float]] = {}
    for setting, report in read_eval_reports(root).items():
        for task, summary in report["tasks"].items():
            results.setdefault(task, {})[setting] = summary["success_rate"]
    return results


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except UnicodeDecodeError as e:
        raise InputError(f"{path} is not a JSON file (not text: {e.reason})") from e
    except json.JSONDecodeError as e:
        raise InputError(f"{path} is not valid JSON ({e})") from e


def read_results(path: str | Path) -> dict[str, dict[str, Any]]:
    """``{task: {setting: rate | {seed: success}}}`` from a JSON file or an ``eval --out`` folder."""
    path = Path(path)
    if path.is_dir():
        return collect_eval_results(path)
    if not path.is_file():
        raise MissingInputError(f"{path}: no such file or folder")
    results = _read_json(path)
    if not isinstance(results, dict) or not results or not all(isinstance(v, dict) for v in results.values()):
        raise InputError(f"{path} must hold a non-empty JSON object {{task: {{setting: rate | {{seed: success}}}}}}")
    return results


# ---------------------------------------------------------------------------------------------- the published result
MINUTES_PHASES: tuple[str, ...] = ("demos", "train", "eval")


def parse_minutes(text: str) -> dict[str, float]:
    """``demos=12,train=80.5,eval=600`` -> ``{"demos": 12.0, "train": 80.5, "eval": 600.0}``: each of
    :data:`MINUTES_PHASES` once, a number >= 0 of minutes."""
    minutes: dict[str, float] = {}
    for item in text.split(","):
        name, sep, value = item.strip().partition("=")
        if not sep or name not in MINUTES_PHASES or name in minutes:
            raise InputError(f"--minutes {text!r}: expected {'=M,'.join(MINUTES_PHASES)}=M, each phase once; "
                             f"got {item.strip()!r}")
        try:
            minutes[name] = float(value)
        except ValueError:
            raise InputError(f"--minutes {text!r}: {name}={value!r} is not a number of minutes") from None
        if not math.isfinite(minutes[name]) or minutes[name] < 0:
            raise InputError(f"--minutes {text!r}: {name}={value!r} must be a number of minutes >= 0")
    missing = [p for p in MINUTES_PHASES if p not in minutes]
    if missing:
        raise InputError(f"--minutes {text!r} lacks {', '.join(missing)}; give each of {', '.join(MINUTES_PHASES)}")
    return minutes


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
    """``{task: rate}`` of the random-pose baseline's ``<root>/none/results.json`` (``python -m eval --checkpoint
    random --out root``) for those of ``tasks`` it has; {} without ``root``."""
    if root is None:
        return {}
    path = Path(root) / "none" / "results.json"
    if not path.is_file():
        raise MissingInputError(f"--random {root}: no none/results.json; run `python -m eval --checkpoint random "
                                f"--tasks ... --out {root}` first")
    report = _read_json(path)
    try:
        checkpoint, setting, summaries = report["checkpoint"]["path"], report["setting"], report["tasks"]
    except (KeyError, TypeError) as e:
        raise InputError(f"{path} is not a results.json of `python -m eval` (no {e})") from e
    if checkpoint != "random" or setting != "none":
        raise InputError(f"--random {root}: {path} is {checkpoint!r} under {setting!r}, not the random-pose "
                         "baseline under 'none'")
    episode_counts({setting: report})
    return {t: summaries[t]["success_rate"] for t in tasks if t in summaries}


def _published_record(checkpoint: dict) -> tuple[dict | None, dict | None]:
    """(the JSON record, {"path", "sha256"}) of the published weights ``checkpoint`` names, or (None, None) when it
    names a trainer checkpoint."""
    path = Path(str(checkpoint.get("path", "")))
    if path.suffix != ".safetensors" or not path.with_suffix(".json").is_file():
        return None, None
    record = _read_json(path.with_suffix(".json"))
    return record, {"path": str(path), "sha256": record.get("sha256"), "step": record.get("step"),
                    "train_seconds": record.get("train_seconds")}


def colosseum_result(reports: Mapping[str, dict], random: Mapping[str, float] | None = None,
                     minutes: Mapping[str, float] | None = None) -> dict:
    """The published result (the ``--write`` JSON, see the module docstring) of ``read_eval_reports``' reports,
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
    record, weights = _published_record(checkpoint)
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
    """The ``--write`` Markdown: :func:`markdown`'s table, our ``none`` per task beside the paper's and the
    random-pose baseline's, and per setting our change beside the paper's."""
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
    minutes = result["minutes"]
    spent = ", ".join(f"{p} {'–' if minutes[p] is None else f'{minutes[p]:.0f}'} min" for p in MINUTES_PHASES)
    commit = result["commit"][:7] if result["commit"] else "–"
    lines += ["", f"Policy trained at commit {commit}; {spent}."]
    return "\n".join(lines) + "\n"


def plot_factor_change(result: dict, path: str | Path, clip: float = 120.0) -> None:
    """The paper's per-factor comparison as bars: per setting (the factors, then ``all``), ours both ways, the
    paper's SAM2Act and RVT-2; bars beyond +-``clip`` % are cut there and labelled with their value."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sam2act_ms.utils.io import write_bytes_atomic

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
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())


def write_result(root: str | Path, prefix: str | Path, random_root: str | Path | None = None,
                 minutes: Mapping[str, float] | None = None) -> dict:
    """Read the evaluations under ``root`` (and the random baseline's under ``random_root``), then write
    ``<prefix>.json``, ``.md`` and ``.png``, each atomically -> the result."""
    from sam2act_ms.utils.io import write_bytes_atomic, write_json_atomic

    reports = read_eval_reports(root)
    tasks = suite_order(sorted({task for report in reports.values() for task in report["tasks"]}))
    result = colosseum_result(reports, random_rates(random_root, tasks), minutes)
    prefix = Path(prefix)
    write_json_atomic(prefix.with_name(prefix.name + ".json"), result)
    write_bytes_atomic(prefix.with_name(prefix.name + ".md"), result_markdown(result).encode())
    plot_factor_change(result, prefix.with_name(prefix.name + ".png"))
    return result


# ---------------------------------------------------------------------------------------------- what to evaluate
def check_suite_tasks(tasks: list[str]) -> None:
    """:class:`InputError` unless ``tasks`` are distinct tasks of The Colosseum suite (no heavy import)."""
    if not tasks:
        raise InputError(f"--tasks names no task; The Colosseum suite: {', '.join(COLOSSEUM_TASKS)}")
    for task in tasks:
        if task not in COLOSSEUM_TASKS:
            raise InputError(f"--tasks: {task!r} is not a task of The Colosseum suite; valid: "
                             f"{', '.join(COLOSSEUM_TASKS)}")
    repeated = sorted({t for t in tasks if tasks.count(t) > 1})
    if repeated:
        raise InputError(f"--tasks names {', '.join(repeated)} more than once")


def evaluation_plan(tasks: list[str], settings: list[str] | None = None) -> list[tuple[str, list[str]]]:
    """``[(setting, [the tasks of tasks it applies to]), ...]`` in SETTINGS order: ``none``, every factor that
    applies to at least one of ``tasks``, ``all``; or only ``settings``, each of which must apply somewhere."""
    check_suite_tasks(tasks)
    from tasks.perturbations.config import applicable_factors
    from tasks.perturbations.factors import ALL, NONE, SETTINGS

    applicable = {t: applicable_factors(t) for t in tasks}
    if settings is not None:
        unknown = [s for s in settings if s not in SETTINGS]
        if unknown or not settings:
            raise InputError(f"--settings: unknown setting(s) {unknown}; valid: {', '.join(SETTINGS)}")
    plan = []
    for setting in SETTINGS:
        if settings is not None and setting not in settings:
            continue
        where = [t for t in tasks if setting == NONE or (setting == ALL and applicable[t]) or setting in applicable[t]]
        if where:
            plan.append((setting, where))
        elif settings is not None:
            raise InputError(f"--settings: {setting} applies to none of {', '.join(tasks)}")
    return plan


def reusable_weights(weights: str | Path, tasks: list[str], steps: int, train_episodes: int) -> str | None:
    """None when the published ``weights`` are a stage-1 policy trained on ``tasks`` (in that order) for ``steps``
    steps on ``train_episodes`` demos per task by the code checked out now; else why not.

    "The code checked out now" can only be told by the git commit (``sam2act_ms.utils.provenance.code_state``):
    both the training's and the current work tree must be at the same commit and not differ from it. The demos'
    demonstrator versions follow from the commit (``tasks.generate`` remakes demos of other code)."""
    from sam2act_ms.models.published import check_published
    from sam2act_ms.utils.provenance import code_state

    path = Path(weights)
    if not path.is_file():
        return f"{path} does not exist"
    try:
        record = check_published(path)
    except InputError as e:
        return str(e)
    config = record.get("training_config") or {}
    data, run = config.get("data") or {}, config.get("run") or {}
    wanted = {"stage": ("stage1", record.get("stage")), "data.tasks": (list(tasks), list(data.get("tasks") or [])),
              "run.steps": (steps, run.get("steps")),
              "data.episodes_per_task": (train_episodes, data.get("episodes_per_task"))}
    for key, (want, got) in wanted.items():
        if want != got:
            return f"{path} has {key}={got!r}, not {want!r}"
    trained, now = (record.get("code") or {}).get("training") or {}, code_state()
    if not now.get("commit"):
        return "the current code has no git commit to compare with"
    if now.get("dirty"):
        return f"the work tree differs from its commit {now['commit'][:7]}, so it cannot be matched"
    if trained.get("commit") != now["commit"] or trained.get("dirty") is not False:
        return (f"{path} was trained by commit {str(trained.get('commit'))[:7]}"
                f"{' (dirty)' if trained.get('dirty') else ''}, not by {now['commit'][:7]}")
    return None


# ---------------------------------------------------------------------------------------------- command line
def build_parser():
    parser = make_parser("eval.colosseum", __doc__)
    parser.add_argument("results", nargs="?", default=None,
                        help="JSON {task: {setting: rate | {seed: success}}}, or an eval --out folder (default: "
                             "none; needed unless --plan or --reusable)")
    parser.add_argument("--write", default=None, metavar="PREFIX",
                        help="write the published result PREFIX.json, .md and .png from an eval --out folder "
                             "(default: print the table only)")
    parser.add_argument("--random", default=None, metavar="DIR",
                        help="with --write: the random-pose baseline's eval --out folder (DIR/none/results.json) "
                             "(default: none, random_none is empty)")
    parser.add_argument("--minutes", default=None, metavar="demos=M,train=M,eval=M",
                        help="with --write: the minutes each phase took (default: none, recorded as null)")
    parser.add_argument("--plan", action="store_true",
                        help="print '<setting> <task> ...' per setting to evaluate for --tasks")
    parser.add_argument("--settings", nargs="+", default=None, metavar="SETTING",
                        help="with --plan: only these settings (default: none, every setting that applies)")
    parser.add_argument("--reusable", default=None, metavar="WEIGHTS",
                        help="exit 0 when these published weights were trained on --tasks for --steps on "
                             "--train-episodes by the current code, else 1 (default: none)")
    parser.add_argument("--tasks", nargs="+", default=None, metavar="TASK",
                        help="with --plan or --reusable: tasks of The Colosseum suite (default: none)")
    parser.add_argument("--steps", type=int, default=None, help="with --reusable: training steps (default: none)")
    parser.add_argument("--train-episodes", type=int, default=None,
                        help="with --reusable: training demos per task (default: none)")
    return parser


def check_arguments(args) -> None:
    """Which mode the arguments ask for, and that it has what it needs; :class:`InputError` otherwise."""
    modes = [name for name, on in (("RESULTS", args.results is not None), ("--plan", args.plan),
                                   ("--reusable", args.reusable is not None)) if on]
    if len(modes) != 1:
        raise InputError(f"give one of RESULTS, --plan or --reusable; got {', '.join(modes) or 'none'}")
    if args.results is None and (args.write or args.random or args.minutes):
        raise InputError("--write, --random and --minutes go with RESULTS, an eval --out folder")
    if args.write is None and (args.random or args.minutes):
        raise InputError("--random and --minutes go with --write")
    if args.settings is not None and not args.plan:
        raise InputError("--settings goes with --plan")
    if args.results is not None and args.tasks is not None:
        raise InputError("--tasks goes with --plan or --reusable; RESULTS names its own tasks")
    if (args.plan or args.reusable) and args.tasks is None:
        raise InputError(f"{modes[0]} needs --tasks")
    if args.reusable:
        for name, value in (("--steps", args.steps), ("--train-episodes", args.train_episodes)):
            if value is None or value < 1:
                raise InputError(f"--reusable needs {name} >= 1, got {value}")
    elif args.steps is not None or args.train_episodes is not None:
        raise InputError("--steps and --train-episodes go with --reusable")
    if args.write is not None:
        from sam2act_ms.utils.cli import check_output_file

        if not Path(args.results).is_dir():
            raise InputError(f"--write needs RESULTS to be an eval --out folder, got {args.results!r}")
        check_output_file(args.write + ".json", "--write")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    with input_errors(parser):
        check_arguments(args)
        if args.plan:
            for setting, tasks in evaluation_plan(args.tasks, args.settings):
                print(setting, *tasks)
            return 0
        if args.reusable:
            check_suite_tasks(args.tasks)
            why = reusable_weights(args.reusable, args.tasks, args.steps, args.train_episodes)
            print(f"{args.reusable}: " + ("trained on these tasks and sizes by the current code" if why is None
                                          else f"not reusable: {why}"))
            return 0 if why is None else 1
        if args.write is not None:
            minutes = None if args.minutes is None else parse_minutes(args.minutes)
            result = write_result(args.results, args.write, args.random, minutes)
            print(result_markdown(result))
            return 0
        results = read_results(args.results)
        check_applicable(results)
        table = markdown(colosseum_table(results), suite_order(list(results)))
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
