"""Closed-loop evaluation of a trained SAM2Act / SAM2Act+ checkpoint (or its published weights) on its tasks.

    python -m eval checkpoint=runs/stage2/checkpoints/last.pt [tasks=ReopenDrawer-v1,PutBlockBack-v1] [episodes=25]
                   [seed_start=1000000] [max_keyframes=25] [perturbation=light_color] [out=runs/eval]
                   [workers=4] [shard=K/N] [video=false | video_episodes=2 video_every=5 video_cameras=front]
    python -m eval checkpoint=results/weights/ReopenDrawer-v1/sam2act_plus.safetensors seed_start=2000000

Episodes use the test seeds (from 1,000,000; demos are generated from 0). Each finished episode is committed as
<out>/<setting>/<task>/seed_<seed>.json, so a rerun skips it when it came from the same checkpoint (the same
file content, by sha256, stage, step and save time: records copied from another machine count); its ``steps``
trace every policy step: the predicted position, quaternion, gripper and ignore-collision flags, the coarse
branch's point, whether the planner reached the pose, and the TCP pose the arm got to. Writes
<out>/<setting>/results.json and results.md (success per task and per variation) and gallery_<task>.png, the
front camera at every keyframe step of the first episodes of each task (one strip per episode, kept as
<task>/seed_<seed>.strip.png). The first ``video_episodes`` episodes of each task also get a video,
<out>/<setting>/<task>/seed_<seed>.mp4 (H.264; ``eval.video``): the front camera (or all cameras tiled) at every
keyframe step and every ``video_every`` control steps between them, with the step, the predicted target and the
subgoals burned in.

``workers=N`` runs the episodes in N processes, each with the policy loaded once and one thread; every worker
commits its own episodes, and the summary is the one a single process writes. ``shard=K/N`` runs only the seeds
whose index from seed_start is K modulo N (K is 0-based: shard 0/2 and 1/2 are the two halves; one shard per
machine, e.g. a SLURM array task) and writes their records and results_shard_K_of_N.json, never results.json.
To merge shards, copy their out folders into one and run the same command without shard: it reruns no
committed episode and writes results.json, results.md and the galleries.

The work is in ``eval.closed_loop`` (what to run, the summary), ``eval.runner`` (the episodes, in this process or
in workers), ``eval.records`` (what is kept on disk), ``eval.gallery`` and ``eval.summary``.
"""
from __future__ import annotations

import logging
import sys
from dataclasses import dataclass
from pathlib import Path

from sam2act_ms.data.seeds import TEST_SEED_START
from sam2act_ms.utils.cli import (InputError, at_least, check_input_file, check_output_dir, command_name,
                                  input_errors, one_of, parse_command, parse_shard, setting)
from sam2act_ms.utils.device import DEVICES

PROG = "eval"
RANDOM_BASELINE = "random"  # eval.baselines.NAME, spelled here so that parsing need not import torch


@dataclass
class EvalConfig:
    checkpoint: str = setting(help="a trainer checkpoint (stage 1 or stage 2), published weights (a .safetensors "
                                   "file of python -m eval.publish, its JSON beside it), or `random` for the "
                                   "random-pose baseline (eval/baselines.py; give tasks)")
    tasks: list[str] | None = setting(None, help="tasks to evaluate (null: the tasks the checkpoint was trained on)")
    episodes: int = setting(25, help="test episodes per task")
    seed_start: int = setting(TEST_SEED_START, help="first test seed (demos use seeds from 0)")
    max_keyframes: int = setting(25, help="policy steps per episode before it counts as failed")
    perturbation: list[str] | None = setting(None, help="Colosseum factor(s), e.g. light_color or all; results go "
                                                        "to <out>/<setting>/ (null: the unperturbed scene)")
    out: str = setting("runs/eval", help="output folder, one <setting>/ folder per perturbation")
    device: str = setting("auto", help="where the policy runs: auto (cuda when available), cpu or cuda")
    workers: int = setting(1, help="processes running episodes, each with the policy loaded once and one thread")
    shard: str | None = setting(None, help="K/N: run only the seeds whose index from seed_start is K modulo N "
                                           "(K 0-based, 0 <= K < N; one shard per machine) and write "
                                           "results_shard_K_of_N.json, not results.json; copy the shards' out "
                                           "folders together and rerun without shard for the whole summary "
                                           "(null: every seed)")
    video: bool = setting(True, help="write <out>/<setting>/<task>/seed_<seed>.mp4 for the first video_episodes "
                                     "episodes of each task")
    video_episodes: int = setting(2, help="episodes filmed per task and setting")
    video_every: int = setting(5, help="control steps between two video frames while the arm moves (rendering "
                                       "them is the cost of a video)")
    video_cameras: str = setting("front", help="front: the front camera; all: every camera tiled")

    def check(self) -> None:
        """Ranges, names and paths that need no heavy import; raises InputError."""
        from tasks.perturbations.factors import parse_factor_names

        for name in ("episodes", "max_keyframes", "workers", "video_episodes", "video_every"):
            at_least(name, getattr(self, name), 1)
        at_least("seed_start", self.seed_start, 0)
        one_of("device", self.device, DEVICES)
        one_of("video_cameras", self.video_cameras, ("front", "all"))
        parse_shard(self.shard)
        if self.tasks is not None and not self.tasks:
            raise InputError("tasks=[] names no task; leave it out for the checkpoint's tasks")
        try:
            parse_factor_names(self.perturbation)
        except ValueError as e:
            raise InputError(f"perturbation: {e}") from e
        if self.checkpoint == RANDOM_BASELINE:
            if not self.tasks:
                raise InputError("checkpoint=random (the random-pose baseline) needs tasks=...")
        else:
            check_input_file(self.checkpoint, "checkpoint")
        check_output_dir(self.out, "out")


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, EvalConfig, argv)
    shard = parse_shard(config.shard)
    with input_errors(command_name(PROG)):
        from tasks.solvers.registry import check_task

        for task in config.tasks or []:  # before the checkpoint loads
            try:
                check_task(task)
            except InputError as e:
                raise InputError(f"tasks: {e}") from e
        if config.device == "cuda":
            from sam2act_ms.utils.device import resolve_device

            resolve_device(config.device)
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
        from eval.closed_loop import evaluate
        from eval.video import VideoOptions

        video = (VideoOptions(config.video_episodes, config.video_every, config.video_cameras == "all")
                 if config.video else None)
        report = evaluate(config.checkpoint, config.tasks, config.episodes, config.seed_start, config.max_keyframes,
                          config.perturbation, config.out, config.device, video, config.workers, shard)
    from eval.records import shard_results_path
    from eval.summary import markdown_table

    print(markdown_table(report["setting"], report["tasks"]))
    if shard is not None:
        print(f"shard {shard[0]}/{shard[1]}: -> {shard_results_path(Path(config.out) / report['setting'], shard)}; "
              "copy the shards' out folders together and run the command without shard for results.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
