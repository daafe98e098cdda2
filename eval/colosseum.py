"""The Colosseum table from per-(task, setting) success rates.

    python -m eval.colosseum results.json      # {task: {setting: rate | {seed: success, ...}}}
    python -m eval.colosseum runs/eval/sam2act_plus   # the <setting>/results.json that `python -m eval` wrote

Averaging convention (the one stated in the README):

- Per task and factor, the signed relative change against the task's baseline:
  ``change% = 100 * (SR_factor - SR_none) / SR_none``. It is signed: a perturbation can raise success.
- A factor's average is the **mean of the per-task changes over the tasks where the factor applies** (each
  task weighs the same, whatever its baseline). Tasks whose baseline success is 0 have no relative change;
  they are left out of the average and listed in ``FactorRow.excluded``.
- The mean success of a factor is the plain mean of its success rates over the tasks where it applies.
- The overall number (Colosseum's "average over all perturbations", SAM2Act's -4.3%) is the mean of the
  14 factors' average changes, each factor counted once (``none`` and ``all`` are not part of it).

A setting missing from a task's results means the factor does not apply there (never a silent baseline).
"""
from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

from tasks.perturbations.factors import FACTORS, NONE, SETTINGS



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
            raise ValueError("an empty {seed: success} mapping has no success rate")
        value = sum(bool(v) for v in value.values()) / len(value)
    rate = float(value)
    if not 0.0 <= rate <= 1.0:
        raise ValueError(f"success rate {value!r} is outside [0, 1]")
    return rate


def colosseum_table(results: Mapping[str, Mapping[str, object]]) -> list[FactorRow]:
    """One row per setting present in ``results`` (in SETTINGS order): per-task success and change vs none."""
    rates = {task: {s: success_rate(v) for s, v in per_task.items()} for task, per_task in results.items()}
    for task, per_task in rates.items():
        unknown = sorted(set(per_task) - set(SETTINGS))
        if unknown:
            raise ValueError(f"{task}: unknown setting(s) {unknown}; valid: {', '.join(SETTINGS)}")
        if NONE not in per_task:
            raise ValueError(f"{task} has no '{NONE}' result: relative changes need the baseline")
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
    values = [r.mean_change_pct for r in rows if r.setting in FACTORS and not math.isnan(r.mean_change_pct)]
    return sum(values) / len(values) if values else math.nan


def markdown(rows: list[FactorRow], tasks: list[str]) -> str:
    """Rows: settings; per task "success (change%)"; then the mean success and the mean change."""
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


def collect_eval_results(root: str | Path) -> dict[str, dict[str, float]]:
    """``{task: {setting: rate}}`` from the ``<root>/<setting>/results.json`` files of ``python -m eval --out root``."""
    results: dict[str, dict[str, float]] = {}
    files = sorted(Path(root).glob("*/results.json"))
    if not files:
        raise FileNotFoundError(f"no <setting>/results.json under {root}; run `python -m eval --out {root}` first")
    for path in files:
        report = json.loads(path.read_text())
        for task, summary in report["tasks"].items():
            results.setdefault(task, {})[report["setting"]] = summary["success_rate"]
    return results


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", help="JSON {task: {setting: rate | {seed: success}}}, or an eval --out folder")
    args = parser.parse_args(argv)
    if Path(args.results).is_dir():
        results = collect_eval_results(args.results)
    else:
        with open(args.results) as f:
            results = json.load(f)
    print(markdown(colosseum_table(results), list(results)))


if __name__ == "__main__":
    main()
