"""LeRobot's dataset format v3.0 (what ``lerobot`` 0.4's ``LeRobotDataset`` reads): its constants, and where each
file of an episode goes."""
from __future__ import annotations

from pathlib import Path

CODEBASE_VERSION = "v3.0"  # LeRobot's dataset format (lerobot >= 0.4.0 reads it)
ROBOT_TYPE = "panda"
CHUNK_SIZE = 1000  # files per chunk folder, LeRobot's default
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-000/file-000.parquet"
TASKS_PATH = "meta/tasks.parquet"
TCP_NAMES = ["x", "y", "z", "qw", "qx", "qy", "qz"]
FLAGS = ("keyframe", "memory_decision", "ignore_collision")
VIDEO_GOP = 2  # frames between stream keyframes: LeRobot's decoders seek to every frame they read
SOURCE_OF_TRUTH = ("The ManiSkill trajectories (h5 + json per episode, sam2act_ms.data.episode_file) are the source "
                   "of truth: replay needs their env_states (python -m tasks.replay traj_path=<h5> "
                   "use_env_states=true), and they hold every control step, depth and the camera parameters. This "
                   "dataset is a view of them at one frame per `stride` control steps.")
PROGRESS_DIR = ".episodes"  # in the partial folder: one commit record per exported episode


def video_key(camera: str) -> str:
    return f"observation.images.{camera}"


def chunk_file(episode_index: int) -> dict[str, int]:
    """One data file and one video file per episode: their chunk and file indices."""
    return {"chunk_index": episode_index // CHUNK_SIZE, "file_index": episode_index % CHUNK_SIZE}


def progress_path(root: Path, index: int) -> Path:
    """The commit record of exported episode ``index`` in the partial folder ``root``."""
    return root / PROGRESS_DIR / f"episode_{index:06d}.json"
