"""An episode's h5 bytes do not depend on the process: groups and datasets are written in sorted order, whatever the
order of the dicts handed to ``write_episode`` (ManiSkill builds each camera's ``rgb`` / ``depth`` from a ``set``
of texture names, so that order follows ``PYTHONHASHSEED``)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

WRITER = r'''
import dataclasses, sys, zlib
import numpy as np
from sam2act_ms.data.episode import Episode, Keyframes, Trajectory
from sam2act_ms.data.episode_file import write_episode

T, K, F = 6, 3, 2
data = lambda name, *shape: np.random.default_rng(zlib.crc32(name.encode())).normal(size=shape)  # by name only
textures = {"Color": "rgb", "PositionSegmentation": "depth"}  # ManiSkill's texture -> modality
camera = lambda cam: {textures[t]: (data(cam + t, F, 4, 4, 3) * 50).astype(np.uint8) if t == "Color" else
                      (data(cam + t, F, 4, 4, 1) * 500).astype(np.int16)
                      for t in list(set(textures))}  # in the order ManiSkill's Camera.get_obs has them
observations = {
    "agent": {"qpos": data("qpos", F, 9), "qvel": data("qvel", F, 9)},
    "sensor_data": {name: camera(name) for name in ("front", "wrist")},
    "sensor_param": {name: {k: data(name + k, F, 3, 4) for k in set(("intrinsic_cv", "extrinsic_cv"))}
                     for name in ("front", "wrist")},
}
known = dict(
    env_id="Synthetic-v1", reset_kwargs={"seed": 7, "options": {}}, control_mode="pd_joint_pos", control_freq=20.0,
    actions=data("actions", T, 8).astype(np.float32),
    env_states={"actors": {n: data(n, T + 1, 13) for n in set(("block", "button", "table"))},
                "articulations": {"panda": data("panda", T + 1, 31)}},
    qpos=data("q", T + 1, 9), qvel=data("qv", T + 1, 9), tcp_pose=data("tcp", T + 1, 7),
    gripper_open=np.ones(T + 1, bool), terminated=np.zeros(T, bool), truncated=np.zeros(T, bool),
    info={k: np.zeros(T + 1, bool) for k in set(("success", "fail", "button_pressed"))},
)
fields = {f.name: known.get(f.name, np.zeros(T, bool)) for f in dataclasses.fields(Trajectory)
          if f.name in known or f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING}
keyframes = Keyframes(**{n: np.array([2, 4, 6]) if n == "index" else np.zeros(K) for n in Keyframes.__dataclass_fields__})
episode = Episode(Trajectory(**fields), keyframes, np.array([0, 6]), observations, True, {"variation": 0})
write_episode(sys.argv[1], episode, {"env_id": "Synthetic-v1", "env_kwargs": {}, "max_episode_steps": 100})
'''


def test_episode_h5_is_byte_identical_across_hash_seeds(tmp_path):
    files = []
    for hash_seed in ("1", "2", "3"):
        out = tmp_path / hash_seed
        env = {**os.environ, "PYTHONHASHSEED": hash_seed}
        subprocess.run([sys.executable, "-c", WRITER, str(out)], cwd=REPO, env=env, check=True, timeout=120)
        files.append((out / "episodes/seed_0000007.h5").read_bytes())
    assert files[0] == files[1] == files[2]
