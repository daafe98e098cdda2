"""Re-render recorded states with cameras: reset(seed, options) + set_state_dict(state_t) + get_obs()."""
from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch

from sam2act_ms.data.episode import NestedArrays, Trajectory, map_nested, stack_nested

STATE_ATOL = 1e-5


class StateRestoreError(RuntimeError):
    """set_state_dict did not reproduce a recorded state: rendered frames would not show the demo."""


def _flatten(tree: dict, prefix: str = "") -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for k, v in tree.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}/"))
        else:
            out[prefix + k] = v.detach().cpu().numpy() if isinstance(v, torch.Tensor) else np.asarray(v)
    return out


def check_state_restored(restored: dict, recorded: dict, where: str) -> None:
    """Raise StateRestoreError unless two state dicts (same batch layout) hold the same keys and values."""
    got, want = _flatten(restored), _flatten(recorded)
    if got.keys() != want.keys():
        raise StateRestoreError(
            f"{where}: state keys differ after set_state_dict: missing {sorted(want.keys() - got.keys())}, "
            f"extra {sorted(got.keys() - want.keys())}"
        )
    for key, value in want.items():
        restored_value = got[key].reshape(value.shape)
        if not np.allclose(restored_value.astype(np.float64), value.astype(np.float64), atol=STATE_ATOL, rtol=STATE_ATOL):
            err = np.max(np.abs(restored_value.astype(np.float64) - value.astype(np.float64)))
            raise StateRestoreError(f"{where}: set_state_dict did not restore {key!r} (max abs error {err:.3g})")


def _to_numpy_unbatched(tree: dict) -> NestedArrays:
    return map_nested(tree, lambda x: (x.detach().cpu().numpy() if isinstance(x, torch.Tensor) else np.asarray(x))[0])


class ObservationRenderer:
    """A second env of the same task with cameras (obs_mode 'rgb+depth', CPU rendering), built once."""

    def __init__(self, env_id: str, image_size: int | None = None, **env_kwargs: Any):
        kwargs: dict[str, Any] = dict(
            obs_mode="rgb+depth", render_backend="cpu", control_mode="pd_joint_pos", num_envs=1
        )
        if image_size is not None:
            kwargs["sensor_configs"] = dict(width=image_size, height=image_size)
        kwargs.update(env_kwargs)
        self.env_kwargs = kwargs
        self.env = gym.make(env_id, **kwargs)

    @property
    def camera_names(self) -> list[str]:
        return list(self.env.unwrapped._sensors.keys())

    def render(self, traj: Trajectory, frames: np.ndarray) -> NestedArrays:
        """Observations of states ``frames`` (increasing) of ``traj``; leaves (F, ...), batch dim dropped."""
        base = self.env.unwrapped
        self.env.reset(**traj.reset_kwargs)
        rendered = []
        for t in np.asarray(frames, dtype=np.int64):
            state = map_nested(traj.state(int(t)), torch.from_numpy)
            base.set_state_dict(state)
            where = f"{traj.env_id} seed {traj.seed} state {t}"
            check_state_restored(base.get_state_dict(), state, where)
            obs = _to_numpy_unbatched(base.get_obs())
            qpos = obs.get("agent", {}).get("qpos")
            if qpos is not None and not np.allclose(qpos, traj.qpos[t], atol=STATE_ATOL):
                raise StateRestoreError(f"{where}: rendered qpos differs from the recorded one")
            tcp = obs.get("extra", {}).get("tcp_pose")
            if tcp is not None and not np.allclose(tcp, traj.tcp_pose[t], atol=1e-4):
                raise StateRestoreError(f"{where}: rendered tcp_pose differs from the recorded one (stale kinematics?)")
            rendered.append(obs)
        return stack_nested(rendered)

    def close(self) -> None:
        self.env.close()
