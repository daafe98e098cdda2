"""Rollout videos (``eval.video``, ``python -m eval video=true``): playable H.264 MP4s with one frame per keyframe step
(held), one every N control steps between, the target marked where each camera sees it; filming does not change
the episode, and an evaluation films the first episodes of each task, again only where a video is missing."""
from __future__ import annotations

import json

import imageio_ffmpeg
import numpy as np
import torch

import eval.__main__ as eval_cli
from eval.rollout import Rollout
from eval.video import KEYFRAME_HOLD, PANEL_PX, VIDEO_FPS, EpisodeVideo, Prediction, VideoOptions
from sam2act_ms.data.episode_file import iter_episodes
from sam2act_ms.utils.video import mp4_info
from test_eval import DemoKeyframes


def decode(path) -> np.ndarray:
    """(N, H, W, 3) uint8 frames of a video file."""
    reader = imageio_ffmpeg.read_frames(str(path))
    width, height = next(reader)["size"]
    return np.stack([np.frombuffer(f, np.uint8).reshape(height, width, 3) for f in reader])


def test_a_rollout_video_films_every_keyframe_step_and_the_motion_between(memorybench_demos, tmp_path):
    episode = next(iter_episodes(memorybench_demos / "ReopenDrawer-v1", load_observations=False))
    rollout = Rollout("ReopenDrawer-v1", image_size=64)
    plain = rollout.run(DemoKeyframes(episode), episode.seed, max_keyframes=2)
    path = tmp_path / "seed.mp4"
    with EpisodeVideo(path, VideoOptions(episodes=1, every=10)) as video:
        filmed = rollout.run(DemoKeyframes(episode), episode.seed, max_keyframes=2, video=video)
    control_steps = int(rollout.physics.unwrapped.elapsed_steps[0])
    first = rollout.observe()  # the final state: what the pictures between keyframes must look like too
    seen = rollout.pictures(["front"])
    rollout.close()
    assert torch.equal(seen["sensor_data"]["front"]["rgb"], first["sensor_data"]["front"]["rgb"])
    # Filming only reads the physics state: the episode is the same.
    assert filmed.steps == plain.steps and filmed.subgoals == plain.subgoals and filmed.keyframes == 2
    assert video.moving_frames == control_steps // 10 > 0
    assert video.frames == KEYFRAME_HOLD * (filmed.keyframes + 1) + video.moving_frames
    info = mp4_info(path)
    assert (info["codec"], info["pix_fmt"], info["fps"]) == ("h264", "yuv420p", VIDEO_FPS)
    assert info["frames"] == video.frames and info["width"] == PANEL_PX and info["height"] > PANEL_PX
    frames = decode(path)
    assert frames.shape == (video.frames, info["height"], PANEL_PX, 3)
    # The last frame is the final front picture scaled up 6x (64 px -> 384), up to the encoder's loss.
    picture = frames[-1, :PANEL_PX].reshape(64, 6, 64, 6, 3).mean(axis=(1, 3))
    assert np.abs(picture - first["sensor_data"]["front"]["rgb"][0].numpy()).mean() < 8


def _camera_obs(cameras: list[str]) -> dict:
    """A black 64² observation of cameras at the origin looking along +z, focal 50 px, centre (32, 32)."""
    intrinsic = torch.tensor([[[50.0, 0.0, 32.0], [0.0, 50.0, 32.0], [0.0, 0.0, 1.0]]])
    extrinsic = torch.cat([torch.eye(3), torch.zeros(3, 1)], dim=1)[None]
    return {"sensor_data": {c: {"rgb": torch.zeros(1, 64, 64, 3, dtype=torch.uint8)} for c in cameras},
            "sensor_param": {c: {"intrinsic_cv": intrinsic, "extrinsic_cv": extrinsic} for c in cameras}}


def test_all_cameras_tile_and_the_target_is_marked_where_each_camera_sees_it(tmp_path):
    cameras = ["front", "left_shoulder", "right_shoulder", "overhead", "wrist"]
    obs = _camera_obs(cameras)
    path = tmp_path / "tiled.mp4"
    with EpisodeVideo(path, VideoOptions(episodes=1, every=1, all_cameras=True)) as video:
        video.begin("synthetic", obs, 2, {"closed": False, "success": False})
        video.keyframe(obs, Prediction(1, np.array([0.2, -0.1, 1.0]), True, False), {"closed": True})
        video.end(obs, {"closed": True, "success": True}, 1)
    frames = decode(path)
    assert frames.shape[:3] == (2 * KEYFRAME_HOLD, frames.shape[1], 3 * PANEL_PX)  # 3 columns, 2 rows of 384 px
    assert frames.shape[1] > 2 * PANEL_PX
    # (0.2, -0.1, 1) m projects to pixel (42, 27) of 64, (254.5, 164.5) of 384: a yellow cross in every panel.
    for row, column in ((0, 0), (0, 2), (1, 1)):
        y, x = row * PANEL_PX + 164, column * PANEL_PX + 254
        red, green, blue = frames[0, y - 1:y + 3, x - 1:x + 3].reshape(-1, 3).mean(axis=0)
        assert red > 150 and green > 120 and blue < 90, (row, column, red, green, blue)
    assert frames[0, 40:60, 40:60].max() < 40  # elsewhere the pictures stay black


def test_eval_films_the_first_episodes_and_a_rerun_films_only_what_is_missing(tmp_path):
    out = tmp_path / "eval"
    argv = ["checkpoint=random", "tasks=ReopenDrawer-v1", "episodes=2", "max_keyframes=1", "video_episodes=1",
            "video_every=20", f"out={out}"]
    assert eval_cli.main(argv) == 0
    task_dir = out / "none/ReopenDrawer-v1"
    video, record, gallery = task_dir / "seed_1000000.mp4", task_dir / "seed_1000000.json", \
        out / "none/gallery_ReopenDrawer-v1.png"
    assert not (task_dir / "seed_1000001.mp4").exists()  # only the first video_episodes are filmed
    info = mp4_info(video)
    assert info["codec"] == "h264" and info["frames"] >= 2 * KEYFRAME_HOLD
    result = json.loads(record.read_text())["result"]
    stamps = {p: p.stat().st_mtime_ns for p in (gallery, task_dir / "seed_1000001.json")}
    video.unlink()
    assert eval_cli.main(argv) == 0  # the episode runs again for its video alone, to the same record
    assert mp4_info(video)["frames"] == info["frames"]
    assert json.loads(record.read_text())["result"]["steps"] == result["steps"]
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    from sam2act_ms.utils.cli import parse_command

    assert parse_command("eval", eval_cli.__doc__, eval_cli.EvalConfig, [*argv, "video=false"]).video is False
