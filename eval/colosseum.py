"""The Colosseum table from per-(task, setting) success rates, and the published Colosseum result.

    python -m eval.colosseum results=results.json      # {task: {setting: rate | {seed: success}}}
    python -m eval.colosseum results=runs/eval/sam2act_plus   # the <setting>/results.json that `python -m eval` wrote
    python -m eval.colosseum results=runs/colosseum/eval out=results/colosseum_cpu.json
                             [random=runs/colosseum/random] [minutes.demos=12 minutes.train=80 minutes.eval=600]
                             [weights=results/weights/colosseum/sam2act.safetensors] [readme=README.md]
    python -m eval.colosseum plan=true tasks=OpenDrawer-v1,CloseBox-v1 [settings=none,light_color,all]
    python -m eval.colosseum reusable=results/weights/colosseum/sam2act.safetensors tasks=... steps=N
                             train_episodes=N augment_yaw_deg=0

The Colosseum suite (``tasks.COLOSSEUM_TASKS``): evaluate a checkpoint trained on the unperturbed suite under each
setting (``python -m eval checkpoint=C tasks=<suite> perturbation=F out=runs/eval/colosseum``, once per setting in
``none``, the factors and ``all``), then ``python -m eval.colosseum results=runs/eval/colosseum``. The table then
has the paper's shape: per task x factor success and each factor's task-average signed change, by the convention
of ``eval.colosseum_table`` (docs/evaluation.md); a result for a factor that does not apply to its task is an error,
not a silent cell.

``out=FILE.json`` writes the published result (``eval.colosseum_result``) from an eval out folder: FILE.json and
FILE.md and FILE.png beside it, each atomically, ours beside the paper's numbers (both ways of averaging) and the
random-pose baseline's. ``readme=PATH`` also puts the result's short table (``readme_table``) between the lines
``<!-- colosseum-table:start -->`` and ``<!-- colosseum-table:end -->`` of that file.

``plan=true`` prints the evaluations ``scripts/colosseum.sh`` runs: one line per setting, ``<setting> <task> ...``,
the tasks it applies to. ``reusable=WEIGHTS`` answers (exit status 0 or 1, and why on stdout) whether published
weights were trained on ``tasks`` for ``steps`` on ``train_episodes`` demos per task with the augmentation's yaw
range ``augment_yaw_deg``, by model and trainer code that is today's (``eval.colosseum_plan.reusable_weights``).
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, fields
from pathlib import Path

from sam2act_ms.utils.cli import (InputError, at_least, check_output_file, command_name, input_errors,
                                  parse_command, phase_minutes, setting)

PROG = "eval.colosseum"


@dataclass
class PhaseMinutes:
    """The minutes each phase of the run took, recorded in the result (all three, or none: null)."""

    demos: float | None = setting(None, help="minutes generating the demos (with out)")
    train: float | None = setting(None, help="minutes training (with out)")
    eval: float | None = setting(None, help="minutes evaluating (with out)")


@dataclass
class ColosseumConfig:
    results: str | None = setting(None, help="a JSON {task: {setting: rate | {seed: success}}}, or the out folder "
                                             "of python -m eval; prints the table (null: plan or reusable)")
    out: str | None = setting(None, help="with results, an eval out folder: write the published result to this "
                                         "*.json file (e.g. results/colosseum_cpu.json) and its .md and .png "
                                         "beside it (null: print the table only)")
    random: str | None = setting(None, help="with out: the random-pose baseline's eval out folder "
                                            "(<random>/none/results.json) (null: random_none is empty)")
    minutes: PhaseMinutes = setting(factory=PhaseMinutes, help="with out: the minutes each phase took")
    weights: str | None = setting(None, help="with out: the published weights that were evaluated (their record "
                                             "gives the training commit and curves; checked by sha256)")
    readme: str | None = setting(None, help="with out: also write the short table between the colosseum-table "
                                            "start and end marker lines of this file (e.g. README.md)")
    plan: bool = setting(False, help="print '<setting> <task> ...' per setting to evaluate for tasks")
    settings: list[str] | None = setting(None, help="with plan: only these settings (null: every setting that "
                                                    "applies)")
    reusable: str | None = setting(None, help="published weights: exit 0 when they were trained on tasks for steps "
                                              "on train_episodes by the current code, else 1 (null: no check)")
    tasks: list[str] | None = setting(None, help="with plan or reusable: tasks of The Colosseum suite")
    steps: int | None = setting(None, help="with reusable: training steps")
    train_episodes: int | None = setting(None, help="with reusable: training demos per task")
    augment_yaw_deg: float | None = setting(None, help="with reusable: the augmentation's yaw range, degrees")

    def check(self) -> None:
        """Which mode the settings ask for, and that it has what it needs; InputError otherwise."""
        from eval.colosseum_plan import check_suite_tasks

        modes = [name for name, on in (("results", self.results is not None), ("plan", self.plan),
                                       ("reusable", self.reusable is not None)) if on]
        if len(modes) != 1:
            raise InputError(f"give one of results=..., plan=true or reusable=...; got {', '.join(modes) or 'none'}")
        given_minutes = self.phase_minutes() is not None
        if self.results is None and (self.out or self.random or given_minutes or self.readme or self.weights):
            raise InputError("out, random, minutes, weights and readme go with results=..., an eval out folder")
        if self.out is None and (self.random or given_minutes or self.readme or self.weights):
            raise InputError("random, minutes, weights and readme go with out=...")
        if self.settings is not None and not self.plan:
            raise InputError("settings goes with plan=true")
        if self.results is not None and self.tasks is not None:
            raise InputError("tasks goes with plan or reusable; results names its own tasks")
        if (self.plan or self.reusable) and self.tasks is None:
            raise InputError(f"{modes[0]} needs tasks=...")
        if self.tasks is not None:
            check_suite_tasks(self.tasks)
        if self.reusable:
            for name in ("steps", "train_episodes", "augment_yaw_deg"):
                if getattr(self, name) is None:
                    raise InputError(f"reusable needs {name}=...")
            at_least("steps", self.steps, 1)
            at_least("train_episodes", self.train_episodes, 1)
            at_least("augment_yaw_deg", self.augment_yaw_deg, 0)
        elif self.steps is not None or self.train_episodes is not None or self.augment_yaw_deg is not None:
            raise InputError("steps, train_episodes and augment_yaw_deg go with reusable=...")
        if self.out is not None:
            if not Path(self.results).is_dir():
                raise InputError(f"out needs results to be an eval out folder, got results={self.results!r}")
            if Path(self.out).suffix != ".json":
                raise InputError(f"out={self.out!r}: the result is a .json file (its .md and .png go beside it)")
            check_output_file(self.out, "out")
        if self.readme is not None:
            from eval.colosseum_result import README_MARKERS
            from sam2act_ms.utils.io import readme_with_table

            readme_with_table(Path(self.readme), "", README_MARKERS)  # the markers are checked before any work

    def phase_minutes(self) -> dict[str, float] | None:
        """``{"demos": m, "train": m, "eval": m}``, or None when no phase's minutes are given; InputError when only
        some are, or one is not a finite number >= 0."""
        return phase_minutes("minutes", {f.name: getattr(self.minutes, f.name) for f in fields(PhaseMinutes)})


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, ColosseumConfig, argv)
    with input_errors(command_name(PROG)):
        if config.plan:
            from eval.colosseum_plan import evaluation_plan

            for name, tasks in evaluation_plan(config.tasks, config.settings):
                print(name, *tasks)
            return 0
        if config.reusable:
            from eval.colosseum_plan import reusable_weights

            why = reusable_weights(config.reusable, config.tasks, config.steps, config.train_episodes,
                                   config.augment_yaw_deg)
            print(f"{config.reusable}: " + ("trained on these tasks and sizes by the current code" if why is None
                                            else f"not reusable: {why}"))
            return 0 if why is None else 1
        if config.out is not None:
            from eval.colosseum_result import README_MARKERS, readme_table, result_markdown, write_result
            from sam2act_ms.utils.io import readme_with_table, write_bytes_atomic

            result = write_result(config.results, config.out, config.random, config.phase_minutes(), config.weights)
            if config.readme is not None:
                text = readme_with_table(Path(config.readme), readme_table(result), README_MARKERS)
                write_bytes_atomic(config.readme, text.encode())
            print(result_markdown(result))
            return 0
        from eval.colosseum_table import check_applicable, colosseum_table, markdown, read_results, suite_order

        results = read_results(config.results)
        check_applicable(results)
        table = markdown(colosseum_table(results), suite_order(list(results)))
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
