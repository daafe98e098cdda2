"""What evaluation knows of a policy: :class:`KeyframePolicy`, and the :class:`KeyframePrediction` it returns.

SAM2Act (``policy.SAM2ActPolicy``), SAM2Act+ (``sam2act_plus.SAM2ActPlus``) and the random-pose baseline
(``eval.baselines.RandomPosePolicy``) implement it; the open and the closed loop (``eval.open_loop``,
``eval.rollout``) use nothing else. An episode is ``reset(seed)``, then one ``predict_keyframe`` per keyframe step.
Only torch: importable without ManiSkill or the networks.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Protocol, runtime_checkable

from torch import Tensor


@dataclass
class KeyframePrediction:
    """One keyframe step of a policy, world frame, B samples."""

    position: Tensor  # (B, 3) m: the action (SAM2Act: the fine branch's point)
    quaternion: Tensor  # (B, 4) wxyz
    gripper_open: Tensor  # (B,) bool
    ignore_collision: Tensor  # (B,) bool
    coarse_position: Tensor  # (B, 3) m: the coarse branch's point, around which the fine views were rendered; NaN
    # for a policy without one (the random-pose baseline)

    @classmethod
    def from_output(cls, out: Mapping[str, Tensor]) -> "KeyframePrediction":
        """From the dict ``SAM2ActPolicy.forward(..., use_targets=False)`` returns."""
        return cls(out["position"], out["quaternion"], out["gripper_open"], out["ignore_collision"],
                   out["coarse_position"])

    def action(self) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """-> (position, quaternion, gripper_open, ignore_collision)."""
        return self.position, self.quaternion, self.gripper_open, self.ignore_collision


@runtime_checkable
class KeyframePolicy(Protocol):
    """A policy that acts keyframe by keyframe, as evaluation drives it."""

    @property
    def cfg(self) -> Any:
        """The config the policy was built from (``SAM2ActConfig``, ``SAM2ActPlusConfig``, ``RandomPoseConfig``)."""

    @property
    def has_memory(self) -> bool:
        """Whether the policy keeps a memory across the keyframe steps of an episode (SAM2Act+'s bank)."""

    def reset(self, seed: int = 0) -> None:
        """Start of the episode of ``seed``: keyframe step 0, memory empty; the random baseline keys its draws by
        ``seed`` (the networks are deterministic and ignore it)."""

    def clear_memory(self) -> None:
        """Empty the memory, keeping the keyframe step (the open loop's ``clear_memory_at_decision``); nothing for
        a policy without memory."""

    def predict_keyframe(self, obs: Mapping[str, Any], instruction: str) -> KeyframePrediction:
        """A ManiSkill rgb+depth observation (batched, B sub-envs; any device) and the task's instruction -> the
        next keyframe. Each call is one keyframe step of the episode since ``reset``."""


__all__ = ["KeyframePolicy", "KeyframePrediction"]
