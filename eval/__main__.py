"""Closed-loop evaluation of a trained SAM2Act / SAM2Act+ checkpoint (or its published weights) on its tasks.

    python -m eval --checkpoint runs/stage2/checkpoints/last.pt [--tasks ReopenDrawer-v1 ...] [--episodes 25]
                   [--seed-start 1000000] [--max-keyframes 25] [--perturbation light_color] [--out runs/eval]
                   [--no-video | --video-episodes 2 --video-every 5 --video-cameras front]
    python -m eval --checkpoint results/weights/ReopenDrawer-v1/sam2act_plus.safetensors --seed-start 2000000

Episodes use the test seeds (from 1,000,000; demos are generated from 0). Each finished episode is committed as
<out>/<setting>/<task>/seed_<seed>.json, so a rerun skips it (when it came from the same checkpoint); its
``steps`` trace every policy step: the predicted position, quaternion, gripper and ignore-collision flags, the
coarse branch's point, whether the planner reached the pose, and the TCP pose the arm got to. Writes
<out>/<setting>/results.json and results.md (success per task and per variation) and a PNG strip of the front
camera at every keyframe step of the first episodes of each task. The first ``--video-episodes`` episodes of each
task also get a video, <out>/<setting>/<task>/seed_<seed>.mp4 (H.264; ``eval.video``): the front camera (or all
cameras tiled) at every keyframe step and every ``--video-every`` control steps between them, with the step, the
predicted target and the subgoals burned in.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import logging
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sam2act_ms.data.seeds import TEST_SEED_START
from sam2act_ms.utils.cli import (InputError, check_input_file, check_output_dir, input_errors, make_parser,
                                  non_negative_int, positive_int)
from sam2act_ms.utils.io import write_bytes_atomic, write_json_atomic

# torch, cv2, ManiSkill and the models are imported where they are used, after the command line is parsed, so
# that --help and bad arguments answer at once.

log = logging.getLogger("eval")
GALLERY_EPISODES = 2
VIDEO_EPISODES, VIDEO_EVERY = 2, 5  # defaults of --video-episodes and --video-every (eval.video.VideoOptions)


def setting_name(perturbation: list[str] | None) -> str:
    from tasks.perturbations.factors import NONE

    return "+".join(perturbation) if perturbation else NONE


def episode_record_path(out: Path, task: str, seed: int) -> Path:
    return out / task / f"seed_{seed:07d}.json"


def episode_video_path(out: Path, task: str, seed: int) -> Path:
    return out / task / f"seed_{seed:07d}.mp4"


def load_done(path: Path, checkpoint_id: dict) -> EpisodeResult | None:
    """A committed episode of the same checkpoint, else None (then it is run again)."""
    from eval.rollout import EpisodeResult

    if not path.exists():
        return None
    try:
        record = json.loads(path.read_text())
        if record["checkpoint"] == checkpoint_id:
            return EpisodeResult(**record["result"])
    except (ValueError, KeyError, TypeError):
        log.warning("%s is unreadable: running the episode again", path)
    return None


def strip_picture(frames: list[np.ndarray], label: str, per_row: int = 13) -> np.ndarray:
    """Front-camera images of one episode in rows of ``per_row``, each numbered with its keyframe step."""
    import cv2

    panels = []
    for i, frame in enumerate(frames):
        image = np.ascontiguousarray(frame[..., :3]).copy()
        cv2.putText(image, str(i), (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (255, 255, 255), 1, cv2.LINE_AA)
        panels.append(image)
    from sam2act_ms.utils.image import tile

    strip = tile(panels, columns=min(per_row, len(panels)), fill=0)
    header = np.zeros((16, strip.shape[1], 3), np.uint8)
    cv2.putText(header, label, (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
    return np.concatenate([header, strip], axis=0)


def write_png(path: Path, rgb: np.ndarray) -> None:
    from sam2act_ms.utils.image import encode_png

    write_bytes_atomic(path, encode_png(rgb))


def summarize(results: list[EpisodeResult]) -> dict:
    by_variation: dict[int, list[bool]] = {}
    for r in results:
        by_variation.setdefault(r.variation, []).append(r.success)
    n = len(results)
    return {
        "episodes": n, "successes": sum(r.success for r in results),
        "success_rate": round(sum(r.success for r in results) / n, 4) if n else None,
        "keyframes_mean": round(float(np.mean([r.keyframes for r in results])), 2) if n else None,
        "planning_failures": sum(r.planning_failures for r in results),
        "per_variation": {str(v): round(sum(s) / len(s), 4) for v, s in sorted(by_variation.items())},
        "closed_loop_decision": decision_summary(results),
    }


def decision_summary(results: list[EpisodeResult]) -> dict | None:
    """MemoryBench: how the episodes' first post-cue decisions went (``eval.rollout.closed_loop_decision``):
    counts of right / wrong / never reached and ``accuracy`` = right / (right + wrong), whose chance level is
    1 / variations. None for tasks without memory decisions."""
    outcomes = [r.closed_loop_decision["outcome"] for r in results if r.closed_loop_decision is not None]
    if not outcomes:
        return None
    right, wrong = outcomes.count("right"), outcomes.count("wrong")
    return {"right": right, "wrong": wrong, "never_reached": outcomes.count("never reached"),
            "accuracy": round(right / (right + wrong), 4) if right + wrong else None}


def markdown_table(setting: str, summaries: dict[str, dict]) -> str:
    lines = [f"Setting `{setting}`", "", "| task | episodes | success rate | per variation | mean keyframes | "
             "planning failures | decision right / wrong / never reached |", "|---|---|---|---|---|---|---|"]
    for task, s in summaries.items():
        per = ", ".join(f"{v}: {rate:.2f}" for v, rate in s["per_variation"].items())
        d = s.get("closed_loop_decision")
        decision = "–" if d is None else f"{d['right']} / {d['wrong']} / {d['never_reached']}"
        lines.append(f"| {task} | {s['episodes']} | {s['success_rate']:.2f} | {per} | {s['keyframes_mean']} | "
                     f"{s['planning_failures']} | {decision} |")
    rates = [s["success_rate"] for s in summaries.values() if s["success_rate"] is not None]
    if rates:
        lines.append(f"| **mean** | | **{np.mean(rates):.2f}** | | | | |")
    return "\n".join(lines) + "\n"


def evaluate(checkpoint: str, tasks: list[str] | None, episodes: int, seed_start: int, max_keyframes: int,
             perturbation: list[str] | None, out: str, device: str = "auto",
             video: VideoOptions | None = None) -> dict:
    """Run (or resume) the evaluation -> the results dict (also ``<out>/<setting>/results.json``); ``video``:
    film the first ``video.episodes`` episodes of each task (None: none). A committed episode runs again when its
    video or its task's gallery is missing (the video does not change the episode)."""
    import torch

    from eval import baselines
    from eval.rollout import EpisodeResult, Rollout
    from eval.video import EpisodeVideo
    from sam2act_ms.models.checkpoint import load_policy
    from sam2act_ms.utils.device import resolve_device
    from tasks.perturbations.factors import SETTINGS

    if episodes < 1 or max_keyframes < 1:
        raise ValueError(f"episodes and max_keyframes must be >= 1, got {episodes} and {max_keyframes}")
    if perturbation:
        unknown = [p for p in perturbation if p not in SETTINGS]
        if unknown:
            raise ValueError(f"unknown perturbation(s) {unknown}; valid: {list(SETTINGS)}")
    torch_device = resolve_device(device, "--device")
    if checkpoint == baselines.NAME:
        policy, info = baselines.RandomPosePolicy(), {"stage": "baseline", "step": 0, "data": {}}
    else:
        policy, info = load_policy(checkpoint, torch_device)
    data = info["data"]
    tasks = tasks or data.get("tasks")
    if not tasks:
        raise InputError(f"{checkpoint} does not record its tasks; pass --tasks")
    setting = setting_name(perturbation)
    out_dir = Path(out) / setting
    checkpoint_id = {"path": checkpoint if checkpoint == baselines.NAME else str(Path(checkpoint).resolve()), "stage": info["stage"], "step": info["step"],
                     "saved_at": info.get("saved_at")}
    summaries: dict[str, dict] = {}
    all_rows: dict[str, list[dict]] = {}
    torch.manual_seed(0)
    for task in tasks:
        rollout: Rollout | None = None
        results: list[EpisodeResult] = []
        strips = []
        gallery = out_dir / f"gallery_{task}.png"
        need_gallery = not gallery.exists()  # then the first episodes run again even when committed
        for seed in tqdm(range(seed_start, seed_start + episodes), desc=f"eval {task}", unit="episode"):
            path = episode_record_path(out_dir, task, seed)
            done = load_done(path, checkpoint_id)
            in_gallery = need_gallery and seed - seed_start < GALLERY_EPISODES
            video_path = episode_video_path(out_dir, task, seed)
            film = video is not None and seed - seed_start < video.episodes and not video_path.exists()
            if done is not None and not in_gallery and not film:
                results.append(done)
                continue
            if rollout is None:
                rollout = Rollout(task, int(data.get("image_size", 128)), perturbation)
            frames: list[np.ndarray] | None = [] if in_gallery else None
            if isinstance(policy, baselines.RandomPosePolicy):
                policy.episode_seed = seed
            with EpisodeVideo(video_path, video) if film else contextlib.nullcontext() as episode_video:
                result = rollout.run(policy, seed, max_keyframes, frames, video=episode_video)
            write_json_atomic(path, {"checkpoint": checkpoint_id, "result": asdict(result)})
            results.append(result)
            if frames:
                strips.append(strip_picture(frames, f"{task} seed {seed} variation {result.variation}: "
                                                    f"{'success' if result.success else 'failure'}"))
        if rollout is not None:
            rollout.close()
        if strips:
            width = max(s.shape[1] for s in strips)
            padded = [np.pad(s, ((0, 0), (0, width - s.shape[1]), (0, 0))) for s in strips]
            write_png(gallery, np.concatenate(padded, axis=0))
        summaries[task] = summarize(results)
        all_rows[task] = [{k: v for k, v in asdict(r).items() if k != "steps"} for r in results]  # traces: per seed
    report = {"checkpoint": checkpoint_id, "setting": setting, "seed_start": seed_start,
              "max_keyframes": max_keyframes, "tasks": summaries, "episodes": all_rows}
    write_json_atomic(out_dir / "results.json", report)
    write_bytes_atomic(out_dir / "results.md", markdown_table(setting, summaries).encode())
    return report


def build_parser():
    parser = make_parser("eval", __doc__)
    parser.add_argument("--checkpoint", required=True,
                        help="a trainer checkpoint (stage 1 or stage 2), published weights (a .safetensors file "
                             "of python -m eval.publish, its JSON beside it), or `random` for the random-pose "
                             "baseline (eval/baselines.py; give --tasks)")
    parser.add_argument("--tasks", nargs="*", default=None, metavar="TASK",
                        help="tasks to evaluate (default: the tasks the checkpoint was trained on)")
    parser.add_argument("--episodes", type=positive_int, default=25, help="test episodes per task")
    parser.add_argument("--seed-start", type=non_negative_int, default=TEST_SEED_START,
                        help="first test seed (demos use seeds from 0)")
    parser.add_argument("--max-keyframes", type=positive_int, default=25,
                        help="policy steps per episode before it counts as failed")
    parser.add_argument("--perturbation", nargs="*", default=None, metavar="FACTOR",
                        help="Colosseum factor(s), e.g. light_color or all; results go to <out>/<setting>/ "
                             "(default: none, the unperturbed scene)")
    parser.add_argument("--out", default="runs/eval", help="output folder, one <setting>/ folder per perturbation")
    parser.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"],
                        help="where the policy runs (auto: cuda when available)")
    parser.add_argument("--video", action=argparse.BooleanOptionalAction, default=True,
                        help="write <out>/<setting>/<task>/seed_<seed>.mp4 for the first --video-episodes episodes "
                             "of each task")
    parser.add_argument("--video-episodes", type=positive_int, default=VIDEO_EPISODES,
                        help="episodes filmed per task and setting")
    parser.add_argument("--video-every", type=positive_int, default=VIDEO_EVERY,
                        help="control steps between two video frames while the arm moves (rendering them is "
                             "the cost of a video)")
    parser.add_argument("--video-cameras", choices=["front", "all"], default="front",
                        help="the front camera, or all cameras tiled")
    return parser


def check_arguments(args) -> None:
    """Input checks before the checkpoint loads: perturbation and task names, the checkpoint file, ``--out``, the
    device. Raises InputError."""
    if args.perturbation:
        from tasks.perturbations.factors import parse_factor_names

        try:
            parse_factor_names(args.perturbation)
        except ValueError as e:
            raise InputError(f"--perturbation: {e}") from e
    if args.tasks:
        from tasks.solvers.registry import check_task

        for task in args.tasks:
            try:
                check_task(task)
            except InputError as e:
                raise InputError(f"--tasks: {e}") from e
    if args.checkpoint == "random":
        if not args.tasks:
            raise InputError("--checkpoint random (the random-pose baseline) needs --tasks")
    else:
        check_input_file(args.checkpoint, "--checkpoint")
    check_output_dir(args.out, "--out")
    if args.device == "cuda":
        from sam2act_ms.utils.device import resolve_device

        resolve_device(args.device, "--device")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    with input_errors(parser):
        check_arguments(args)
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
        from eval.video import VideoOptions

        video = VideoOptions(args.video_episodes, args.video_every, args.video_cameras == "all") if args.video \
            else None
        report = evaluate(args.checkpoint, args.tasks, args.episodes, args.seed_start, args.max_keyframes,
                          args.perturbation, args.out, args.device, video)
    print(markdown_table(report["setting"], report["tasks"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
