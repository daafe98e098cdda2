"""The MemoryBench table's per-factor block: each task's published policies evaluated closed loop under every
Colosseum factor (``make memorybench-factors``, ``scripts/memorybench_factors.sh``).

The evaluations live in ``<root>/<task>/<policy>/<setting>/results.json`` (``python -m eval`` with
``perturbation=<setting>``). The block, ``memorybench_cpu.json``'s ``"factors"``, reads::

    {task: {policy: {setting: {"success", "episodes", "per_variation", "subgoals", "closed_loop_decision",
                               "planning_failures", "keyframes_mean", "weights_sha256", "provenance"}}}}

``provenance`` holds the evaluation's code commit, test seeds and wall time, as the table's rows do. An entry is
stale when its ``weights_sha256`` is not the sha256 of the weights the table's row of that task and policy
publishes: the factor evaluation then measured other weights than the row.
"""
from __future__ import annotations

from pathlib import Path

from eval.memorybench_report import NAMES
from eval.memorybench_rows import POLICIES, closed_loop_row, read_evaluation
from sam2act_ms.utils.cli import InputError
from sam2act_ms.utils.io import write_figure_png
from tasks.perturbations.factors import ALL, FACTORS

FACTOR_SETTINGS = (*FACTORS, ALL)
"""The settings a per-factor entry may have: the 14 factors and all of them at once (``none`` is the table's row)."""


def factor_entry(results: dict, task: str) -> dict:
    """One (task, policy, setting)'s entry from its ``python -m eval`` results.json."""
    row = closed_loop_row(results, task)
    assert row is not None, task
    summary = results["tasks"][task]
    return {"success": row["success"], "episodes": row["episodes"], "per_variation": row["per_variation"],
            "subgoals": row["subgoals"], "closed_loop_decision": row["closed_loop_decision"],
            "planning_failures": summary["planning_failures"], "keyframes_mean": summary["keyframes_mean"],
            "weights_sha256": results["checkpoint"]["sha256"],
            "provenance": {"evaluation_code": row["provenance"]["evaluation_code"],
                           "test_seeds": row["provenance"]["test_seeds"],
                           "wall_seconds": row["provenance"]["wall_seconds"]["evaluation"]}}


def collect_factors(root: Path, previous: dict | None = None) -> tuple[dict, list[str]]:
    """-> (the block from the evaluations under ``root``, with the entries of ``previous`` that ``root`` lacks;
    the "task policy setting" entries kept from ``previous``). :class:`InputError` when ``root`` is not a folder,
    holds a setting that is not a factor, or holds nothing."""
    if not root.is_dir():
        raise InputError(f"factors={str(root)!r} is not a folder; run `make memorybench-factors` first")
    found: dict[str, dict[str, dict]] = {}
    for task_dir in sorted(p for p in root.iterdir() if p.is_dir()):
        for policy in POLICIES:
            for setting_dir in sorted(p for p in (task_dir / policy).glob("*") if p.is_dir()):
                if setting_dir.name not in FACTOR_SETTINGS:
                    raise InputError(f"factors: {setting_dir} is not a factor's evaluation; the settings are "
                                     f"{', '.join(FACTOR_SETTINGS)}")
                results = read_evaluation(setting_dir / "results.json")
                if results is not None and task_dir.name in results.get("tasks", {}):
                    found.setdefault(task_dir.name, {}).setdefault(policy, {})[setting_dir.name] = \
                        factor_entry(results, task_dir.name)
    if not found and not previous:
        raise InputError(f"factors={str(root)!r} holds no finished evaluation (<task>/<policy>/<factor>/"
                         "results.json)")
    block: dict[str, dict[str, dict]] = {}
    kept = []
    for task in sorted(set(found) | set(previous or {})):
        for policy in POLICIES:
            new, old = found.get(task, {}).get(policy, {}), (previous or {}).get(task, {}).get(policy, {})
            entries = {s: new.get(s) or old.get(s) for s in FACTOR_SETTINGS if s in new or s in old}
            kept += [f"{task} {policy} {s}" for s in entries if s not in new]
            if entries:
                block.setdefault(task, {})[policy] = entries
    return block, kept


def stale_factor_entries(block: dict, table: dict) -> list[tuple[str, str, str]]:
    """(task, policy, setting) of the entries whose weights are not the ones the table's row publishes."""
    stale = []
    for task, policies in block.items():
        for policy, entries in policies.items():
            published = ((table.get(task, {}).get(policy) or {}).get("weights") or {}).get("sha256")
            stale += [(task, policy, s) for s, e in entries.items() if e["weights_sha256"] != published]
    return stale


def _columns(block: dict) -> list[tuple[str, str]]:
    """(task, policy) of the block's columns: its tasks in order, each policy it has."""
    return [(task, policy) for task in block for policy in POLICIES if policy in block[task]]


def _cell(entry: dict | None) -> str:
    if entry is None:
        return "–"
    d = entry["closed_loop_decision"] or {}
    decisions = f" ({d['right']}/{d['wrong']}/{d['never_reached']})" if d else ""
    return f"{100 * entry['success']:.0f}{decisions}"


def factors_markdown(block: dict, table: dict, stale: list[tuple[str, str, str]] | None = None) -> str:
    """Success % per factor (rows) and task and policy (columns), with the closed-loop decisions right / wrong /
    never reached, the unperturbed row (``none``, the table's) first; a stale entry is marked."""
    columns = _columns(block)
    header = " | ".join(f"{task} {NAMES[policy]}" for task, policy in columns)
    lines = [f"| setting | {header} |", "|---|" + "---|" * len(columns)]
    none = [table.get(task, {}).get(policy) for task, policy in columns]
    lines.append("| none (the table's row) | " + " | ".join(_cell(row) for row in none) + " |")
    episodes = {e["episodes"] for p in block.values() for entries in p.values() for e in entries.values()}
    for setting in FACTOR_SETTINGS:
        entries = [block[task][policy].get(setting) for task, policy in columns]
        if not any(entries):
            continue
        cells = [_cell(e) + (" (stale)" if (t, p, setting) in (stale or []) else "")
                 for (t, p), e in zip(columns, entries)]
        lines.append(f"| {setting} | " + " | ".join(cells) + " |")
    means = []
    for task, policy in columns:
        rates = [e["success"] for s, e in block[task][policy].items() if s in FACTORS]
        means.append(f"{100 * sum(rates) / len(rates):.0f} ({len(rates)} factors)" if rates else "–")
    lines.append("| **mean over the factors** | " + " | ".join(means) + " |")
    n = "/".join(str(n) for n in sorted(episodes))
    return (f"Success % under each Colosseum factor ({n} test episodes per cell, variations cycled; in brackets the "
            "closed-loop memory decisions right / wrong / never reached):\n\n" + "\n".join(lines) + "\n")


def plot_factors(block: dict, table: dict, path: Path) -> None:
    """A heat map of success per factor (rows, ``none`` first) and task and policy (columns)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    columns = _columns(block)
    settings = ["none", *(s for s in FACTOR_SETTINGS if any(s in block[t][p] for t, p in columns))]
    values = np.full((len(settings), len(columns)), np.nan)
    for j, (task, policy) in enumerate(columns):
        row = table.get(task, {}).get(policy)
        values[0, j] = np.nan if row is None else row["success"]
        for i, setting in enumerate(settings[1:], start=1):
            entry = block[task][policy].get(setting)
            values[i, j] = np.nan if entry is None else entry["success"]
    fig, ax = plt.subplots(figsize=(max(5.0, 1.5 + 1.3 * len(columns)), 0.9 + 0.32 * len(settings)))
    ax.imshow(values, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
    for (i, j), v in np.ndenumerate(values):
        ax.text(j, i, "–" if np.isnan(v) else f"{100 * v:.0f}", ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(columns)), [f"{t.removesuffix('-v1')}\n{NAMES[p]}" for t, p in columns], fontsize=8)
    ax.set_yticks(range(len(settings)), settings, fontsize=8)
    ax.set_title("MemoryBench success % under each Colosseum factor", fontsize=10)
    write_figure_png(fig, path, dpi=90)


def evaluations_to_run(table_path: str | Path, episodes: int, tasks: list[str], policies: list[str],
                       settings: list[str]) -> list[str]:
    """``"task policy setting"`` of each evaluation ``make memorybench-factors`` still has to run: those whose entry
    in the table file's block is missing, has fewer than ``episodes`` episodes, or measured other weights than the
    row publishes (so a fresh machine, whose ``runs/`` is gone, runs only what the published block lacks).
    :class:`InputError` for a policy or setting that is not one."""
    from eval.memorybench_rows import read_document

    for name, values, allowed in (("policies", policies, tuple(POLICIES)), ("settings", settings, FACTOR_SETTINGS)):
        if bad := [v for v in values if v not in allowed]:
            raise InputError(f"{name}: {bad} are not among {', '.join(allowed)}")
    document = read_document(Path(table_path)) or {}
    block, table = document.get("factors") or {}, document.get("tasks") or {}
    stale = set(stale_factor_entries(block, table))
    todo = []
    for task in tasks:
        for policy in policies:
            for setting in settings:
                entry = block.get(task, {}).get(policy, {}).get(setting)
                if entry is None or entry["episodes"] < episodes or (task, policy, setting) in stale:
                    todo.append(f"{task} {policy} {setting}")
    return todo
