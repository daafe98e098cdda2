"""The rows of the MemoryBench table, read from ``make reproduce``'s run folders, and whether each is still what
today's code would measure.

Per task folder ``<runs>/<task>/`` (written by ``scripts/reproduce_task.sh``): ``eval_<policy>/none/results.json``
(closed loop, ``python -m eval``), ``offline_<policy>/offline.json`` (open loop, ``eval.offline``) and
``stage1/summary.json`` / ``stage2/summary.json`` / ``metrics.jsonl`` (training), for the policies ``sam2act`` and
``sam2act_plus``; and the random-pose baseline's closed loop of every task, ``<runs>/random/none/results.json``
(``python -m eval checkpoint=random``). A row::

    {"success": 0.0-1.0, "memory_decision": 0.0-1.0, "episodes": N, "per_variation": {..},
     "closed_loop_decision": {"right", "wrong", "never_reached", "accuracy"},
     "subgoals": {name: share of episodes}, "open_loop": {..},
     "training": {"steps", "seconds", "steps_per_second", "augment": {..}, "curve": [[step, {..}], ..]},
     "provenance": {"commit", "dirty", "demonstrator_versions", "machine", "test_seeds",
                    "wall_seconds": {"training", "evaluation"}},
     "weights": {"path", "sha256"} | null,
     "minutes": {"demos", "stage1", "stage2", "eval"} | null}

``provenance`` comes from the stage's ``summary.json`` (the commit and machine it trained on, its demos'
demonstrator versions, its wall time) and the closed loop's records (the test seeds, the evaluation's wall time,
``evaluation_code``: the commit that wrote its results.json); the random baseline has no training, so only the
latter. ``minutes`` are the task's wall minutes per phase of ``scripts/reproduce_task.sh`` (summed over its resumed
runs, ``<runs>/<task>/phase_seconds``; the same in both policies' rows, null where not recorded). ``weights`` names
the published weights of the policy (``eval.publish``) when ``publish_row`` wrote them from the checkpoint the closed loop evaluated, and is null otherwise: a row says explicitly whether it has weights.
"""
from __future__ import annotations

import json
from pathlib import Path

from eval.records import require_results_version
from sam2act_ms.data.task_ids import MEMORYBENCH_TASKS
from sam2act_ms.utils.cli import InputError
from sam2act_ms.utils.config import load_yaml

POLICIES = {"sam2act": "stage1", "sam2act_plus": "stage2"}
BASELINE = "random"  # <runs>/random/: ``python -m eval checkpoint=random`` over every task
CODE_PARTS = {  # the code a row's numbers depend on besides its demonstrators (``stale_reasons``)
    # not how published weights are stored: a file that reads differently fails its sha256 check
    "model": ("sam2act_ms/models", ":(exclude)sam2act_ms/models/published.py", "sam2act_ms/geometry", "configs/model"),
    "trainer": ("trainer", ":(exclude)trainer/bench.py", "sam2act_ms/data", "configs/train"),  # not its benchmark
    "executor": ("eval/__main__.py", "eval/closed_loop.py", "eval/runner.py", "eval/records.py", "eval/summary.py",
                 "eval/rollout.py", "eval/prediction.py", "eval/open_loop.py", "eval/held_out_demos.py",
                 "eval/baselines.py", "tasks/planner.py"),
}


def read_json_file(path: Path) -> dict | None:
    """The JSON in ``path``, None when there is no such file; :class:`InputError` when it is not JSON."""
    from sam2act_ms.utils.io import read_json

    return read_json(path) if path.is_file() else None


TABLE_FORMAT_VERSION = 1
"""``format_version`` of ``memorybench_cpu.json``: ``{"format_version": 1, "tasks": {task: {policy: row}}}``, and
the optional per-factor block ``"factors"`` (``eval.memorybench_factors``)."""


def read_document(path: Path) -> dict | None:
    """The table file ``path`` (``memorybench_cpu.json``: ``{"format_version", "tasks", "factors"?}``), None when
    there is none; :class:`InputError` when it is not JSON or of another format version."""
    from sam2act_ms.utils.io import require_format_version

    document = read_json_file(path)
    if document is not None:
        require_format_version(document, TABLE_FORMAT_VERSION, path,
                               "move it aside and run `make reproduce` (or python -m eval.memorybench runs=...) "
                               "again")
    return document


def read_table(path: Path) -> dict | None:
    """The ``{task: {policy: row}}`` of the table file ``path`` (``read_document``), None when there is none."""
    document = read_document(path)
    return None if document is None else document["tasks"]


def table_document(table: dict, factors: dict | None = None) -> dict:
    """What ``memorybench_cpu.json`` holds for ``table`` (``{task: {policy: row}}``) and the per-factor block
    (``eval.memorybench_factors``; left out when None): ``read_document``'s inverse."""
    document = {"format_version": TABLE_FORMAT_VERSION, "tasks": table}
    if factors is not None:
        document["factors"] = factors
    return document


def read_evaluation(path: Path) -> dict | None:
    """An evaluation's ``results.json`` or ``offline.json`` (``read_json_file``), refused when it is of another
    format version (``eval.records.require_results_version``)."""
    report = read_json_file(path)
    if report is not None:
        require_results_version(report, path)
    return report


def closed_loop_row(results: dict | None, task: str) -> dict | None:
    """Success, per variation and subgoal shares of one task in an ``eval`` results.json, or None if it is absent."""
    if results is None or task not in results.get("tasks", {}):
        return None
    summary, episodes = results["tasks"][task], results["episodes"][task]
    subgoals: dict[str, float] = {}
    for name in episodes[0]["subgoals"] if episodes else []:
        if name not in ("success",):
            subgoals[name] = round(sum(bool(e["subgoals"].get(name)) for e in episodes) / len(episodes), 4)
    provenance = {"commit": None, "dirty": None, "demonstrator_versions": None, "machine": None,
                  "evaluation_code": results.get("code"), "test_seeds": seed_ranges([e["seed"] for e in episodes]),
                  "wall_seconds": {"training": None, "evaluation": round(sum(e["seconds"] for e in episodes), 1)}}
    return {"success": summary["success_rate"], "episodes": summary["episodes"],
            "per_variation": summary["per_variation"], "subgoals": subgoals,
            "closed_loop_decision": summary.get("closed_loop_decision"),
            "memory_decision": None, "open_loop": None, "training": None, "provenance": provenance, "weights": None,
            "minutes": None}


def seed_ranges(seeds: list[int]) -> str:
    """[1000000, 1000001, 1000002, 1000005] -> "1000000-1000002, 1000005"."""
    runs: list[list[int]] = []
    for seed in sorted(seeds):
        if runs and seed == runs[-1][1] + 1:
            runs[-1][1] = seed
        else:
            runs.append([seed, seed])
    return ", ".join(str(a) if a == b else f"{a}-{b}" for a, b in runs)


def training_provenance(row: dict, summary: dict) -> None:
    """Fill ``row["provenance"]`` from a stage's ``summary.json`` (what older trainers did not record stays None)."""
    code = summary.get("code") or {}
    row["provenance"].update(commit=code.get("commit"), dirty=code.get("dirty"), machine=summary.get("machine"),
                             demonstrator_versions=summary.get("demonstrator_versions"))
    row["provenance"]["wall_seconds"]["training"] = summary.get("seconds")


def publish_row(row: dict, task_dir: Path, task: str, policy: str, evaluated: dict, weights_dir: Path) -> None:
    """Publish the policy's ``<stage>/checkpoints/last.pt`` to ``<weights_dir>/<task>/<policy>.safetensors``
    (``eval.publish``), after checking it is the checkpoint its closed loop evaluated (``evaluated``: the results'
    ``checkpoint``, same step and save time), and name it in ``row["weights"]`` (``{"path", "sha256"}``). A
    trainer that did not record its demonstrator versions leaves them to what ``eval.publish`` finds."""
    from eval.publish import publish_state
    from sam2act_ms.models.checkpoint import load_checkpoint

    checkpoint = task_dir / POLICIES[policy] / "checkpoints" / "last.pt"
    if not checkpoint.is_file():
        raise InputError(f"publish_weights: {checkpoint} is missing; the weights of {task} {policy} cannot be "
                         "published")
    state = load_checkpoint(checkpoint)
    if (state["step"], state.get("saved_at")) != (evaluated.get("step"), evaluated.get("saved_at")):
        raise InputError(f"publish_weights: {checkpoint} (step {state['step']}) is not the checkpoint "
                         f"{task_dir / f'eval_{policy}'} evaluated (step {evaluated.get('step')}); evaluate it again")
    out = weights_dir / task / f"{policy}.safetensors"
    record = publish_state(state, out)
    row["weights"] = {"path": str(out), "sha256": record["sha256"]}
    provenance = row["provenance"]
    provenance["demonstrator_versions"] = provenance["demonstrator_versions"] or record["demonstrator_versions"]


def policy_row(task_dir: Path, task: str, policy: str, weights_dir: Path | None = None) -> dict | None:
    """One policy's numbers on one task, or None when its closed-loop results are missing; with ``weights_dir``
    its weights are published there (``publish_row``)."""
    results = read_evaluation(task_dir / f"eval_{policy}" / "none" / "results.json")
    row = closed_loop_row(results, task)
    if row is None:
        return None
    offline = read_evaluation(task_dir / f"offline_{policy}" / "offline.json")
    if offline is not None and task in offline.get("tasks", {}):
        r = offline["tasks"][task]
        memory = r["memory_decision"]
        row["memory_decision"] = memory["accuracy"]
        row["open_loop"] = {"episodes": r["episodes"], "memory_decisions": memory["count"],
                            "memory_chance": memory["chance"],
                            "fine_cm_median": (r["overall"]["fine_cm"] or {}).get("median"),
                            "within_2cm": (r["overall"]["fine_cm"] or {}).get("within_2cm"),
                            "gripper_acc": r["overall"]["gripper_acc"]}
    train = read_json_file(task_dir / POLICIES[policy] / "summary.json")
    if train is not None:
        row["training"] = {k: train.get(k) for k in ("steps", "seconds", "steps_per_second")}
        training_provenance(row, train)
        config = task_dir / POLICIES[policy] / "config.yaml"
        if config.is_file():  # the SE(3) augmentation the stage trained with (the one setting the tasks differ in)
            row["training"]["augment"] = load_yaml(config).get("augment")
        row["training"]["curve"] = learning_curve(task_dir / POLICIES[policy] / "metrics.jsonl", task)
    row["minutes"] = phase_minutes(task_dir / "phase_seconds")
    if weights_dir is not None:
        publish_row(row, task_dir, task, policy, results["checkpoint"], weights_dir)
    return row


def phase_minutes(path: Path) -> dict[str, float] | None:
    """{phase: wall minutes} from the ``<phase> <seconds>`` lines of ``scripts/lib/phases.sh``'s file, None when
    there is none."""
    if not path.is_file():
        return None
    minutes = {}
    for line in path.read_text().splitlines():
        phase, seconds = line.split()
        minutes[phase] = round(int(seconds) / 60, 1)
    return minutes


def learning_curve(metrics: Path, task: str) -> list[list]:
    """[[step, {metric: value}], ...] from the ``eval/<task>/...`` records of a run's metrics.jsonl."""
    if not metrics.is_file():
        return []
    prefix = f"eval/{task}/"
    points = []
    for line in metrics.read_text().splitlines():
        record = json.loads(line)
        values = {k[len(prefix):]: v for k, v in record.items() if k.startswith(prefix)}
        if values:
            points.append([int(record["step"]), values])
    return points


def collect(runs: Path, previous: dict | None = None, weights_dir: Path | None = None) -> tuple[dict, list[str]]:
    """-> (table, the "task policy" rows kept from ``previous`` because ``runs`` lacks them). With ``weights_dir``
    the weights of every trained row found in ``runs`` are published there."""
    if not runs.is_dir():
        raise InputError(f"runs={str(runs)!r} is not a folder; run `make reproduce` (or scripts/reproduce_task.sh) "
                         "first")
    baseline = read_evaluation(runs / BASELINE / "none" / "results.json")
    found: dict[str, dict] = {}
    for task_dir in sorted(p for p in runs.iterdir() if p.is_dir() and p.name != BASELINE):
        rows = {policy: policy_row(task_dir, task_dir.name, policy, weights_dir) for policy in POLICIES}
        found[task_dir.name] = {policy: row for policy, row in rows.items() if row is not None}
    if previous is None and not any(found.values()) and baseline is None:
        raise InputError(f"runs={str(runs)!r} holds no task with closed-loop results (<task>/eval_<policy>/none/ or "
                         f"{BASELINE}/none/)")
    for task in (baseline or {}).get("tasks", {}):
        found.setdefault(task, {})[BASELINE] = closed_loop_row(baseline, task)
    table: dict[str, dict] = {}
    kept = []
    for task in sorted(set(found) | set(previous or {})):
        rows = {}
        for policy in (*POLICIES, BASELINE):
            if policy in found.get(task, {}):
                rows[policy] = found[task][policy]
            elif policy in (previous or {}).get(task, {}):
                rows[policy] = previous[task][policy]
                kept.append(f"{task} {policy}")
        if rows:
            table[task] = rows
    return table, kept


def stale_reasons(task: str, policy: str, row: dict) -> list[str]:
    """Why ``row`` may not be what today's code would measure, [] when nothing says so: its demos came from
    another demonstrator version, or the code of a ``CODE_PARTS`` part differs (``changed_code``) between the
    commit that made the row (the training's for ``model`` and ``trainer``, the evaluation's for ``executor``)
    and this checkout, or that commit was not recorded, was dirty, or is not in this clone's history."""
    from sam2act_ms.utils.provenance import changed_code
    from tasks.generation.version import demonstrator_version

    provenance = row.get("provenance") or {}
    training = {"commit": provenance.get("commit"), "dirty": provenance.get("dirty")}
    evaluation = provenance.get("evaluation_code") or (training if policy != BASELINE else {})
    reasons = []
    if policy != BASELINE:
        recorded, today = (provenance.get("demonstrator_versions") or {}).get(task), demonstrator_version(task)
        if recorded != [today]:
            reasons.append(f"demonstrators: its demos are of version {recorded}, today's is {today}")
    for part, paths in CODE_PARTS.items():
        if policy == BASELINE and part != "executor":  # no training, no network: the executor runs its poses
            continue
        code = evaluation if part == "executor" else training
        if not code.get("commit"):
            reasons.append(f"{part}: the code that made it was not recorded")
        elif code.get("dirty") is not False:
            reasons.append(f"{part}: made from a work tree that differed from commit {code['commit'][:7]}")
        elif (changed := changed_code(code["commit"], paths)) is None:
            reasons.append(f"{part}: commit {code['commit'][:7]} is not in this clone's history")
        elif changed:
            reasons.append(f"{part}: {', '.join(changed)} changed since {code['commit'][:7]}")
    return reasons


def stale_rows(table: dict) -> dict[tuple[str, str], list[str]]:
    """{(task, policy): its ``stale_reasons``} of the rows of ``table`` that are stale."""
    stale = {}
    for task, rows in table.items():
        for policy, row in rows.items():
            if reasons := stale_reasons(task, policy, row):
                stale[(task, policy)] = reasons
    return stale


def tasks_to_run(runs: Path, previous: dict | None) -> list[tuple[str, str]]:
    """[(task or ``random``, "run" | "rerun")] that ``make reproduce`` must (re)run so that every row of the table
    is there and fresh: "rerun" when ``runs`` holds a finished but stale row of it (its run folder was made by
    other code and must be moved aside first), "run" when a row is missing (also a run that is not finished:
    it resumes) or only the earlier table's copy of it is stale."""
    try:
        found = collect(runs)[0]
    except InputError:  # no folder, or nothing finished in it yet
        found = {}
    plan = []
    for task in (*MEMORYBENCH_TASKS, BASELINE):
        policies = (BASELINE,) if task == BASELINE else tuple(POLICIES)
        task_ids = MEMORYBENCH_TASKS if task == BASELINE else (task,)
        rows_found = [(t, p, found.get(t, {}).get(p)) for t in task_ids for p in policies]
        rows_previous = [(t, p, (previous or {}).get(t, {}).get(p)) for t in task_ids for p in policies]
        if any(row is not None and stale_reasons(t, p, row) for t, p, row in rows_found):
            plan.append((task, "rerun"))
        elif any(row is None and (kept is None or stale_reasons(t, p, kept))
                 for (t, p, row), (_, _, kept) in zip(rows_found, rows_previous)):
            plan.append((task, "run"))
    return plan

