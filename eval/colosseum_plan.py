"""What ``scripts/colosseum.sh`` runs for The Colosseum result: the settings to evaluate and the tasks each applies
to (``python -m eval.colosseum plan=true``), and whether published weights can be evaluated instead of training
anew (``python -m eval.colosseum reusable=WEIGHTS``)."""
from __future__ import annotations

from pathlib import Path

from sam2act_ms.data.task_ids import COLOSSEUM_TASKS
from sam2act_ms.utils.cli import InputError


def check_suite_tasks(tasks: list[str]) -> None:
    """:class:`InputError` unless ``tasks`` are distinct tasks of The Colosseum suite (no heavy import)."""
    if not tasks:
        raise InputError(f"tasks names no task; The Colosseum suite: {', '.join(COLOSSEUM_TASKS)}")
    for task in tasks:
        if task not in COLOSSEUM_TASKS:
            raise InputError(f"tasks: {task!r} is not a task of The Colosseum suite; valid: "
                             f"{', '.join(COLOSSEUM_TASKS)}")
    repeated = sorted({t for t in tasks if tasks.count(t) > 1})
    if repeated:
        raise InputError(f"tasks names {', '.join(repeated)} more than once")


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
            raise InputError(f"settings: unknown setting(s) {unknown}; valid: {', '.join(SETTINGS)}")
    plan = []
    for setting in SETTINGS:
        if settings is not None and setting not in settings:
            continue
        where = [t for t in tasks if setting == NONE or (setting == ALL and applicable[t]) or setting in applicable[t]]
        if where:
            plan.append((setting, where))
        elif settings is not None:
            raise InputError(f"settings: {setting} applies to none of {', '.join(tasks)}")
    return plan


def reusable_weights(weights: str | Path, tasks: list[str], steps: int, train_episodes: int,
                     augment_yaw_deg: float) -> str | None:
    """None when the published ``weights`` are a stage-1 policy trained on ``tasks`` (in that order) for ``steps``
    steps on ``train_episodes`` demos per task with the augmentation's yaw range ``augment_yaw_deg``, by code that
    trains what today's code would, on demos of today's demonstrators; else why not.

    "Code that trains what today's would": the training's commit was recorded clean, and the model and trainer
    code (``eval.memorybench_rows.CODE_PARTS``, as for a MemoryBench row) has not changed between it and this work
    tree (``sam2act_ms.utils.provenance.changed_code``); a change elsewhere (the evaluation, the docs) keeps them."""
    from eval.memorybench_rows import CODE_PARTS
    from sam2act_ms.models.published import check_published
    from sam2act_ms.utils.provenance import changed_code
    from tasks.generation.version import demonstrator_version

    path = Path(weights)
    if not path.is_file():
        return f"{path} does not exist"
    try:
        record = check_published(path)
    except InputError as e:
        return str(e)
    config = record.get("training_config") or {}
    data, run, augment = config.get("data") or {}, config.get("run") or {}, config.get("augment") or {}
    wanted = {"stage": ("stage1", record.get("stage")), "data.tasks": (list(tasks), list(data.get("tasks") or [])),
              "run.steps": (steps, run.get("steps")),
              "data.episodes_per_task": (train_episodes, data.get("episodes_per_task")),
              "augment.yaw_range_deg": (float(augment_yaw_deg), augment.get("yaw_range_deg"))}
    for key, (want, got) in wanted.items():
        if want != got:
            return f"{path} has {key}={got!r}, not {want!r}"
    trained = (record.get("code") or {}).get("training") or {}
    if not trained.get("commit"):
        return f"{path} does not record the code that trained it"
    commit = trained["commit"]
    if trained.get("dirty") is not False:
        return f"{path} was trained from a work tree that differed from commit {commit[:7]}"
    for part in ("model", "trainer"):
        changed = changed_code(commit, CODE_PARTS[part])
        if changed is None:
            return f"{path} was trained by commit {commit[:7]}, which is not in this clone's history"
        if changed:
            return f"{path} was trained by commit {commit[:7]}; its {part} code changed since: {', '.join(changed)}"
    versions = record.get("demonstrator_versions") or {}
    for task in tasks:
        if versions.get(task) != [today := demonstrator_version(task)]:
            return (f"{path} was trained on {task} demos of demonstrator version {versions.get(task)}, "
                    f"not today's {today}")
    return None

