"""Generate scripted demonstrations.

    python -m tasks.generate tasks=ReopenDrawer-v1 [episodes=100] [out=data/demos] [seed_start=S] [workers=W]
        [shard=K/N] [mcap=true] [obs_every=N] [image_size=PX] [variation=K] [perturbation=FACTOR,...]

The tasks run one after another, each into ``<out>/<task>/``. Each seed runs the task's registered demonstrator in
a state-only env wrapped in a DemoRecorder, finds the keyframes in the dense record, re-renders every
``obs_every``-th state and every keyframe in a second env with cameras, and writes
``<out>/<task>/episodes/seed_<seed>.{h5,json}`` (format: sam2act_ms.data.episode_file), plus ``seed_<seed>.mcap``
with ``mcap=true``. ``<out>/<task>/summary.json`` sums up the requested seed range.

Seeds (``sam2act_ms.data.seeds``): training demos use seeds from ``TRAIN_SEED_START`` (0), the validation demos a
training run scores itself on (``data.eval_demos``) seeds from ``VALIDATION_SEED_START`` (900,000), test/evaluation
episodes seeds from ``TEST_SEED_START`` (1,000,000); a range may not straddle the test boundary, so no test seed is
trained on. Use a separate ``out`` for each range (summary.json describes the last run's range).

``shard=K/N`` runs only the seeds whose index from seed_start is K modulo N (K 0-based: 0/2 and 1/2 are the two
halves; one shard per machine, e.g. a SLURM array task) and sums them up in
``<out>/<task>/summary_shard_K_of_N.json``, never summary.json. To merge shards, copy their ``out`` folders into
one and run the same command without shard: it reuses every committed episode and writes summary.json.

Re-running is safe: committed episodes are kept, failed seeds are kept as failed (``retry_failed=true`` runs them
again), and partial or altered episodes (no commit record, size/hash mismatch) are deleted and generated again, as
are episodes and failures recorded by other demonstrator code (``demonstrator_version``). Output is deterministic
per seed when the demonstrator is (screw motions are; mplib 0.1.1 does not expose the seeds of its RRT and IK
sampling). A demo counts as succeeded when the demonstrator returns True and the env's final ``success`` flag
agrees; failed demos keep no trajectory. The work lives in :mod:`tasks.generation`.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass

from sam2act_ms.data.seeds import TEST_SEED_START, TRAIN_SEED_START, VALIDATION_SEED_START
from sam2act_ms.utils.cli import (InputError, check_output_dir, command_name, input_errors, parse_command,
                                  parse_shard, setting)
from tasks.generation.config import GenerateConfig

PROG = "tasks.generate"


@dataclass
class GenerateCommandConfig:
    tasks: list[str] = setting(help="ManiSkill env ids with a registered demonstrator, generated one after another, "
                                    "each into <out>/<task>/")
    episodes: int = setting(GenerateConfig.episodes, help="seeds per task, from seed_start")
    out: str = setting(GenerateConfig.out, help="demos root: episodes go to <out>/<task>/episodes/")
    seed_start: int = setting(GenerateConfig.seed_start,
                              help=f"first seed (train: {TRAIN_SEED_START}, validation: {VALIDATION_SEED_START}, "
                                   f"test: {TEST_SEED_START})")
    workers: int = setting(GenerateConfig.workers, help="processes generating seeds in parallel")
    shard: str | None = setting(None, help="K/N: generate only the seeds whose index from seed_start is K modulo N "
                                           "(K 0-based, 0 <= K < N; one shard per machine) and write "
                                           "summary_shard_K_of_N.json, not summary.json; copy the shards' out "
                                           "folders together and rerun without shard for the whole summary (null: "
                                           "every seed)")
    mcap: bool = setting(GenerateConfig.mcap, help="also write one Foxglove MCAP per episode")
    obs_every: int = setting(GenerateConfig.obs_every, help="render every N-th state besides the keyframes")
    image_size: int | None = setting(GenerateConfig.image_size,
                                     help="camera resolution in pixels, square (null: the task's, 128)")
    variation: int | None = setting(GenerateConfig.variation,
                                    help="force one variation on every seed (null: cycle them, seed % variations)")
    perturbation: list[str] | None = setting(None, help="Colosseum factor(s) applied to the demos and their "
                                                        "observations (e.g. light_color, or all); use a separate out "
                                                        "per setting (null: none, unperturbed)")
    retry_failed: bool = setting(GenerateConfig.retry_failed, help="run seeds recorded as failed again")

    def check(self) -> None:
        from tasks.perturbations.factors import parse_factor_names

        if not self.tasks:
            raise InputError("tasks is empty: name at least one env id")
        repeated = sorted({t for t in self.tasks if self.tasks.count(t) > 1})
        if repeated:
            raise InputError(f"tasks names {repeated} more than once")
        try:
            parse_factor_names(self.perturbation)
        except ValueError as e:
            raise InputError(str(e)) from None
        for task in self.tasks:
            self.for_task(task).validate()
        check_output_dir(self.out, "out")

    def for_task(self, task: str) -> GenerateConfig:
        """The run of one of ``tasks``."""
        return GenerateConfig(
            task=task, episodes=self.episodes, out=self.out, seed_start=self.seed_start, workers=self.workers,
            mcap=self.mcap, obs_every=self.obs_every, image_size=self.image_size, variation=self.variation,
            perturbation=tuple(self.perturbation) if self.perturbation else None, retry_failed=self.retry_failed,
            shard=parse_shard(self.shard),
        )


def main(argv: list[str] | None = None) -> int:
    command = parse_command(PROG, __doc__, GenerateCommandConfig, argv)
    import gymnasium as gym

    import tasks.envs  # noqa: F401  (registers the task pack)
    from tasks.generation.run import generate
    from tasks.solvers.registry import check_task

    runs = [command.for_task(task) for task in command.tasks]
    with input_errors(command_name(PROG)):
        for config in runs:  # every task checked before the first demo runs
            check_task(config.task, config.variation)
            if config.perturbation is not None:  # a factor that does not apply to the task: gym.make's ValueError
                try:
                    gym.make(config.task, obs_mode="none", render_backend="none", **config.env_kwargs()).close()
                except ValueError as e:
                    raise InputError(f"perturbation={list(config.perturbation)} on {config.task}: {e}") from e
    for config in runs:
        summary = generate(config)
        rate = "–" if summary["success_rate"] is None else f"{summary['success_rate']:.2f}"  # None: an empty shard
        print(
            f"{config.task}: {summary['episodes_succeeded']}/{summary['episodes_requested']} succeeded "
            f"(success_rate {rate}), keyframes_mean {summary['keyframes_mean']}, "
            f"{summary['seconds']} s -> {config.summary_path()}"
        )
        if summary["slowest"]:
            print("slowest: " + ", ".join(f"seed {r['seed']} {r['seconds']:.1f} s ({r['status']})"
                                          for r in summary["slowest"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
