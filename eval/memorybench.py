"""The published MemoryBench table: SAM2Act and SAM2Act+ side by side, per task, from ``make reproduce``'s runs.

    python -m eval.memorybench --runs runs/memorybench --out results/memorybench_cpu

Reads, per task folder ``<runs>/<task>/`` (written by ``scripts/reproduce_task.sh``): ``eval_<policy>/none/
results.json`` (closed loop, ``python -m eval``), ``offline_<policy>/offline.json`` (open loop, ``eval.offline``)
and ``stage1/summary.json`` / ``stage2/summary.json`` / ``metrics.jsonl`` (training), for the policies ``sam2act``
and ``sam2act_plus``; and the random-pose baseline's closed loop of every task, ``<runs>/random/none/results.json``
(``python -m eval --checkpoint random``). Writes ``<out>.json``::

    {"<task id>": {"sam2act": {"success": 0.0-1.0, "memory_decision": 0.0-1.0, "episodes": N, "per_variation": {..},
                               "closed_loop_decision": {"right", "wrong", "never_reached", "accuracy"},
                               "subgoals": {name: share of episodes}, "open_loop": {..},
                               "training": {"steps", "seconds", "steps_per_second", "augment": {..},
                                            "curve": [[step, {..}], ..]},
                               "provenance": {"commit", "dirty", "demonstrator_versions", "machine",
                                              "test_seeds", "wall_seconds": {"training", "evaluation"}},
                               "weights": {"path", "sha256"} | null},
                   "sam2act_plus": {...}, "random": {...}}, ...}

``provenance`` comes from the stage's ``summary.json`` (the commit and machine it trained on, its demos'
demonstrator versions, its wall time) and the closed loop's records (the test seeds, the evaluation's wall time,
``evaluation_code``: the commit that wrote its results.json); the random baseline has no training, so only the
latter. ``weights`` names the published weights of the policy
(``eval.publish``) when ``--publish-weights DIR`` wrote them, as ``DIR/<task>/<policy>.safetensors`` from the
checkpoint the closed loop evaluated, and is null otherwise: a row says explicitly whether it has weights.

``<out>.md``: the same as a table beside the paper's numbers, with each row's commit (short; "–" for rows from
before commits were recorded) and "(stale)" after it when the row may not be what today's code measures
(``stale_reasons``, printed on stdout: its demos' demonstrator version, or the model, trainer or executor code of
``CODE_PARTS`` differs from this checkout's), and ``<out>_curves.png``: the in-training open-loop metrics (``run.eval_every`` on
the validation demos) of both stages, per task. ``--readme PATH`` also puts the table between the lines
``<!-- memorybench-table:start -->`` and ``<!-- memorybench-table:end -->`` of that file.

``make reproduce`` may span machines or days whose ``runs/`` folder is not kept, so a row found in ``<out>.json``
but not in ``--runs`` is kept (and named on stdout); a row found in ``--runs`` replaces it. ``--plan`` writes
nothing and prints what ``make reproduce`` (scripts/reproduce.sh) must run for every row to be there and fresh:
``<task> run`` (missing or stale only in ``<out>.json``), ``<task> rerun`` (a finished but stale run under
``--runs``: moved aside first), ``random run|rerun``. The curves picture
shows the tasks whose rows have their curves (rows written before curves were recorded have none, and are named on
stdout); when no task has them, the existing picture is left as it is.
"""
from __future__ import annotations

import io
import json
import sys
from pathlib import Path

from sam2act_ms.data.task_ids import MEMORYBENCH_TASKS
from sam2act_ms.utils.cli import InputError, check_input_file, check_output_dir, input_errors, make_parser
from sam2act_ms.utils.config import load_yaml
from sam2act_ms.utils.io import write_bytes_atomic, write_json_atomic
from sam2act_ms.utils.provenance import short_commit

POLICIES = {"sam2act": "stage1", "sam2act_plus": "stage2"}
BASELINE = "random"  # <runs>/random/: ``python -m eval --checkpoint random`` over every task
NAMES = {"sam2act": "SAM2Act", "sam2act_plus": "SAM2Act+", BASELINE: "random pose"}
PAPER = {  # SAM2Act paper, Table 3 (MemoryBench success, %)
    "ReopenDrawer-v1": {"sam2act": 48, "sam2act_plus": 84},
    "PutBlockBack-v1": {"sam2act": 35, "sam2act_plus": 100},
    "RearrangeBlock-v1": {"sam2act": 82, "sam2act_plus": 99},
}
CODE_PARTS = {  # the code a row's numbers depend on besides its demonstrators (``stale_reasons``)
    "model": ("sam2act_ms/models", "sam2act_ms/geometry", "configs/model"),
    "trainer": ("trainer", "sam2act_ms/data", "configs/train"),
    "executor": ("eval/__main__.py", "eval/rollout.py", "eval/open_loop.py", "eval/baselines.py", "tasks/planner.py"),
}
README_MARKERS = ("<!-- memorybench-table:start -->", "<!-- memorybench-table:end -->")


def _read(path: Path) -> dict | None:
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except ValueError as e:
        raise InputError(f"{path} is not JSON ({e})") from e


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
            "memory_decision": None, "open_loop": None, "training": None, "provenance": provenance, "weights": None}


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
        raise InputError(f"--publish-weights: {checkpoint} is missing; the weights of {task} {policy} cannot be "
                         "published")
    state = load_checkpoint(checkpoint)
    if (state["step"], state.get("saved_at")) != (evaluated.get("step"), evaluated.get("saved_at")):
        raise InputError(f"--publish-weights: {checkpoint} (step {state['step']}) is not the checkpoint "
                         f"{task_dir / f'eval_{policy}'} evaluated (step {evaluated.get('step')}); evaluate it again")
    out = weights_dir / task / f"{policy}.safetensors"
    record = publish_state(state, out)
    row["weights"] = {"path": str(out), "sha256": record["sha256"]}
    provenance = row["provenance"]
    provenance["demonstrator_versions"] = provenance["demonstrator_versions"] or record["demonstrator_versions"]


def policy_row(task_dir: Path, task: str, policy: str, weights_dir: Path | None = None) -> dict | None:
    """One policy's numbers on one task, or None when its closed-loop results are missing; with ``weights_dir``
    its weights are published there (``publish_row``)."""
    results = _read(task_dir / f"eval_{policy}" / "none" / "results.json")
    row = closed_loop_row(results, task)
    if row is None:
        return None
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
        training_provenance(row, train)
        config = task_dir / POLICIES[policy] / "config.yaml"
        if config.is_file():  # the SE(3) augmentation the stage trained with (the one setting the tasks differ in)
            row["training"]["augment"] = load_yaml(config).get("augment")
        row["training"]["curve"] = learning_curve(task_dir / POLICIES[policy] / "metrics.jsonl", task)
    if weights_dir is not None:
        publish_row(row, task_dir, task, policy, results["checkpoint"], weights_dir)
    return row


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
        raise InputError(f"--runs {runs} is not a folder; run `make reproduce` (or scripts/reproduce_task.sh) first")
    baseline = _read(runs / BASELINE / "none" / "results.json")
    found: dict[str, dict] = {}
    for task_dir in sorted(p for p in runs.iterdir() if p.is_dir() and p.name != BASELINE):
        rows = {policy: policy_row(task_dir, task_dir.name, policy, weights_dir) for policy in POLICIES}
        found[task_dir.name] = {policy: row for policy, row in rows.items() if row is not None}
    if previous is None and not any(found.values()) and baseline is None:
        raise InputError(f"--runs {runs} holds no task with closed-loop results (<task>/eval_<policy>/none/ or "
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
    from tasks.generate import demonstrator_version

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


def readme_with_table(path: Path, table_md: str) -> str:
    """The text of ``path`` with the lines between its two ``README_MARKERS`` lines replaced by ``table_md``;
    :class:`InputError` unless each marker is there once, on a line of its own, the start before the end."""
    lines = check_input_file(path, "--readme").read_text().splitlines(keepends=True)
    found = [[i for i, line in enumerate(lines) if line.strip() == marker] for marker in README_MARKERS]
    if [len(f) for f in found] != [1, 1] or found[0][0] > found[1][0]:
        raise InputError(f"--readme {path}: needs the line {README_MARKERS[0]} and, below it, the line "
                         f"{README_MARKERS[1]}, once each, around the table; found {[len(f) for f in found]}")
    start, end = found[0][0], found[1][0]
    return "".join(lines[:start + 1]) + table_md + "".join(lines[end:])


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
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())


def main(argv: list[str] | None = None) -> int:
    parser = make_parser("eval.memorybench", __doc__)
    parser.add_argument("--runs", default="runs/memorybench", help="the per-task run folders of make reproduce")
    parser.add_argument("--out", default="results/memorybench_cpu", help="writes <out>.json and <out>.md")
    parser.add_argument("--publish-weights", default=None, metavar="DIR",
                        help="also publish each trained row's weights as DIR/<task>/<policy>.safetensors (e.g. "
                             "results/weights); default: none, the rows found in --runs then say weights: null")
    parser.add_argument("--readme", default=None, metavar="PATH",
                        help="also write the table between the memorybench-table start and end marker lines of "
                             "this file (e.g. README.md); default: no file")
    parser.add_argument("--plan", action="store_true",
                        help="write nothing; print '<task> run|rerun' per task (or 'random') whose rows are "
                             "missing or stale, what make reproduce runs (default: off)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    if args.plan:
        with input_errors(parser):
            for task, action in tasks_to_run(Path(args.runs), _read(out.with_suffix(".json"))):
                print(task, action)
        return 0
    with input_errors(parser):
        if args.readme is not None:
            readme_with_table(Path(args.readme), "")  # the markers are checked before anything is written
        if args.publish_weights is not None:
            check_output_dir(args.publish_weights, "--publish-weights")
        weights_dir = None if args.publish_weights is None else Path(args.publish_weights)
        table, kept = collect(Path(args.runs), _read(out.with_suffix(".json")), weights_dir)
    stale = stale_rows(table)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out.with_suffix(".json"), table)
    write_bytes_atomic(out.with_suffix(".md"), markdown(table, stale).encode())
    if args.readme is not None:
        write_bytes_atomic(args.readme, readme_with_table(Path(args.readme), markdown(table, stale)).encode())
    if kept:
        print(f"kept from the earlier {out.with_suffix('.json')} (not in {args.runs}): {', '.join(kept)}")
    for (task, policy), reasons in stale.items():
        print(f"stale (make reproduce runs it again): {task} {policy}: " + "; ".join(reasons))
    curves, missing = learning_curves(table)
    picture = out.with_name(out.name + "_curves.png")
    if curves:
        plot_curves(curves, picture)
    elif picture.exists():
        print(f"{picture} left as it is: no task of the table has its learning curves")
    if missing:
        print(f"no learning curves (rows from before they were recorded): {', '.join(missing)}")
    print(markdown(table, stale))
    return 0


if __name__ == "__main__":
    sys.exit(main())
