"""The published MemoryBench table: SAM2Act and SAM2Act+ side by side, per task, from ``make reproduce``'s runs.

    python -m eval.memorybench runs=runs/memorybench out=results [publish_weights=results/weights] [readme=README.md]
    python -m eval.memorybench runs=runs/memorybench out=results plan=true
    python -m eval.memorybench runs=null factors=runs/memorybench_factors out=results

Reads the run folders under ``runs`` (``eval.memorybench_rows``: per task the closed loop, the open loop and the
training of both policies, and the random-pose baseline's closed loop) and writes into the ``out`` folder
``memorybench_cpu.json`` (``{"format_version": 1, "tasks": {task: {policy: row}}}``), ``memorybench_cpu.md`` (the same as a table beside the
paper's numbers, with each row's commit, short, "–" for rows from before commits were recorded, and "(stale)" after
it when the row may not be what today's code measures: ``eval.memorybench_rows.stale_reasons``, printed on stdout:
its demos' demonstrator version, or the model, trainer or executor code of ``CODE_PARTS`` differs from this
checkout's) and ``memorybench_cpu_curves.png`` (the in-training open-loop metrics, ``run.eval_every`` on the
validation demos, of both stages, per task). ``publish_weights=DIR`` publishes each trained row's weights as
``DIR/<task>/<policy>.safetensors`` (``eval.publish``) from the checkpoint its closed loop evaluated, and the row
names them (else its ``weights`` is null). ``readme=PATH`` also puts the table between the lines
``<!-- memorybench-table:start -->`` and ``<!-- memorybench-table:end -->`` of that file.

``make reproduce`` may span machines or days whose ``runs/`` folder is not kept, so a row found in the earlier
``<out>/memorybench_cpu.json`` but not in ``runs`` is kept (and named on stdout); a row found in ``runs`` replaces
it. ``plan=true`` writes nothing and prints what ``make reproduce`` (scripts/reproduce.sh) must run for every row
to be there and fresh: ``<task> run`` (missing, or stale only in the earlier table), ``<task> rerun`` (a finished
but stale run under ``runs``: moved aside first), ``random run|rerun``. The curves picture shows the tasks whose
rows have their curves (rows written before curves were recorded have none, and are named on stdout); when no task
has them, the existing picture is left as it is.

``factors=DIR`` (``make memorybench-factors``) also reads the published policies' evaluations under each Colosseum
factor, ``DIR/<task>/<policy>/<factor>/results.json``, into the file's ``"factors"`` block
(``eval.memorybench_factors``; entries the earlier file has and ``DIR`` lacks are kept, and without ``factors`` the
earlier block is kept as it is) and writes ``memorybench_cpu_factors.md`` and ``_factors.png``, success per factor
beside the unperturbed row. ``runs=null`` keeps the earlier file's rows as they are (for ``factors`` alone).
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from sam2act_ms.utils.cli import check_output_dir, command_name, input_errors, parse_command, setting

PROG = "eval.memorybench"
TABLE_NAME = "memorybench_cpu"
"""The table's file names in the ``out`` folder: ``memorybench_cpu.json``, ``.md`` and ``_curves.png``."""


@dataclass
class MemoryBenchConfig:
    runs: str | None = setting("runs/memorybench", help="the per-task run folders of make reproduce (null: the "
                                                        "rows of the earlier memorybench_cpu.json as they are)")
    out: str = setting("results", help="folder of memorybench_cpu.json, .md and _curves.png (the rows of its "
                                       "earlier memorybench_cpu.json that runs lacks are kept)")
    publish_weights: str | None = setting(None, help="also publish each trained row's weights as "
                                                     "<publish_weights>/<task>/<policy>.safetensors (e.g. "
                                                     "results/weights) (null: none; the rows found in runs then "
                                                     "say weights: null)")
    readme: str | None = setting(None, help="also write the table between the memorybench-table start and end "
                                            "marker lines of this file, e.g. README.md (null: no file)")
    factors: str | None = setting(None, help="also read the per-factor evaluations <factors>/<task>/<policy>/"
                                             "<factor>/ (make memorybench-factors) into the file's factors block "
                                             "and write memorybench_cpu_factors.md and .png (null: keep the "
                                             "earlier block)")
    plan: bool = setting(False, help="write nothing; print '<task> run|rerun' per task (or 'random') whose rows "
                                     "are missing or stale, what make reproduce runs")

    def check(self) -> None:
        from eval.memorybench_report import README_MARKERS
        from sam2act_ms.utils.io import readme_with_table

        check_output_dir(self.out, "out")
        if self.publish_weights is not None:
            check_output_dir(self.publish_weights, "publish_weights")
        if self.readme is not None:
            readme_with_table(Path(self.readme), "", README_MARKERS)  # the markers are checked before any writing

    def path(self, suffix: str) -> Path:
        """``<out>/memorybench_cpu<suffix>``."""
        return Path(self.out) / f"{TABLE_NAME}{suffix}"


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, MemoryBenchConfig, argv)
    from eval.memorybench_factors import collect_factors, factors_markdown, plot_factors, stale_factor_entries
    from eval.memorybench_report import README_MARKERS, learning_curves, markdown, plot_curves
    from eval.memorybench_rows import collect, read_document, stale_rows, table_document, tasks_to_run
    from sam2act_ms.utils.cli import InputError
    from sam2act_ms.utils.io import readme_with_table, write_bytes_atomic, write_json_atomic

    with input_errors(command_name(PROG)):
        document = read_document(config.path(".json")) or {}
        previous, factors = document.get("tasks"), document.get("factors")
        if config.runs is None:
            if previous is None or config.plan or config.publish_weights is not None:
                raise InputError(f"runs=null needs an earlier {config.path('.json')} to keep the rows of, and "
                                 "neither plan nor publish_weights")
            table, kept = previous, []
        elif config.plan:
            for task, action in tasks_to_run(Path(config.runs), previous):
                print(task, action)
            return 0
        else:
            weights_dir = None if config.publish_weights is None else Path(config.publish_weights)
            table, kept = collect(Path(config.runs), previous, weights_dir)
        if config.factors is not None:
            factors, kept_factors = collect_factors(Path(config.factors), factors)
            if kept_factors:
                print(f"kept from the earlier {config.path('.json')} (not in {config.factors}): "
                      f"{', '.join(kept_factors)}")
    stale = stale_rows(table)
    write_json_atomic(config.path(".json"), table_document(table, factors))
    if config.factors is not None:
        stale_factors = stale_factor_entries(factors, table)
        write_bytes_atomic(config.path("_factors.md"), factors_markdown(factors, table, stale_factors).encode())
        plot_factors(factors, table, config.path("_factors.png"))
        for task, policy, factor in stale_factors:
            print(f"stale factor entry (its weights are not the row's): {task} {policy} {factor}")
    write_bytes_atomic(config.path(".md"), markdown(table, stale).encode())
    if config.readme is not None:
        write_bytes_atomic(config.readme, readme_with_table(Path(config.readme), markdown(table, stale),
                                                                README_MARKERS).encode())
    if kept:
        print(f"kept from the earlier {config.path('.json')} (not in {config.runs}): {', '.join(kept)}")
    for (task, policy), reasons in stale.items():
        print(f"stale (make reproduce runs it again): {task} {policy}: " + "; ".join(reasons))
    curves, missing = learning_curves(table)
    picture = config.path("_curves.png")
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
