"""The Colosseum table: per task and setting success, each factor's signed change against the unperturbed
``none``, and the results it is made from (a JSON ``{task: {setting: rate | {seed: success}}}`` or the
``<setting>/results.json`` files of ``python -m eval``).

Averaging convention (stated in docs/evaluation.md):

- Per task and factor, the signed relative change against the task's baseline:
  ``change% = 100 * (SR_factor - SR_none) / SR_none``. It is signed: a perturbation can raise success.
- A factor's average is the **mean of the per-task changes over the tasks where the factor applies** (each
  task weighs the same, whatever its baseline). Tasks whose baseline success is 0 have no relative change;
  they are left out of the average and listed in ``FactorRow.excluded``.
- The mean success of a factor is the plain mean of its success rates over the tasks where it applies.
- The overall number is the mean of the 14 factors' average changes, each factor counted once (``none`` and
  ``all`` are not part of it).

A setting missing from a task's results means the factor does not apply there (never a silent baseline); a
result for a factor that does not apply to its task (the task's ``configs/colosseum/<task>.yaml``) is an error.
Tasks are listed in the suite's (the paper's table's) order.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from sam2act_ms.data.task_ids import COLOSSEUM_TASKS
from eval.records import require_results_version
from sam2act_ms.utils.cli import InputError, MissingInputError
from sam2act_ms.utils.io import read_json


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
    """``{setting: report}`` from the ``<root>/<setting>/results.json`` files of ``python -m eval out=root`` (each
    checked to be one: a ``setting``, and per task a ``success_rate`` and ``episodes``)."""
    files = sorted(Path(root).glob("*/results.json"))
    if not files:
        raise MissingInputError(f"no <setting>/results.json under {root}; run `python -m eval checkpoint=... "
                                f"out={root}` first")
    reports: dict[str, dict] = {}
    where: dict[str, Path] = {}
    for path in files:
        report = read_json(path)
        require_results_version(report, path)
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
    """``{task: {setting: rate}}`` from the ``<root>/<setting>/results.json`` files of ``python -m eval out=root``."""
    results: dict[str, dict[str, float]] = {}
    for setting, report in read_eval_reports(root).items():
        for task, summary in report["tasks"].items():
            results.setdefault(task, {})[setting] = summary["success_rate"]
    return results


def read_results(path: str | Path) -> dict[str, dict[str, Any]]:
    """``{task: {setting: rate | {seed: success}}}`` from a JSON file or the ``out`` folder of ``python -m eval``."""
    path = Path(path)
    if path.is_dir():
        return collect_eval_results(path)
    if not path.is_file():
        raise MissingInputError(f"{path}: no such file or folder")
    results = read_json(path)
    if not isinstance(results, dict) or not results or not all(isinstance(v, dict) for v in results.values()):
        raise InputError(f"{path} must hold a non-empty JSON object {{task: {{setting: rate | {{seed: success}}}}}}")
    return results

