"""One keyframe prediction of a policy as numpy, the step both loops share: the open loop scores it against the
demo's next keyframe (``eval.open_loop``), the closed loop carries it out (``eval.rollout``)."""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np
import torch

from sam2act_ms.models.protocol import KeyframePolicy


def predict_step(policy: KeyframePolicy, obs: Mapping[str, Any], instruction: str
                 ) -> tuple[np.ndarray, np.ndarray, bool, bool, np.ndarray]:
    """``policy.predict_keyframe`` of the first sub-env, as numpy: fine position (3,), quaternion (4,), gripper
    open, ignore collision, coarse position (3,) (nan when the policy has no coarse point)."""
    p = policy.predict_keyframe(obs, instruction)

    def vector(x: torch.Tensor) -> np.ndarray:
        return x[0].detach().double().cpu().numpy()

    return (vector(p.position), vector(p.quaternion), bool(p.gripper_open[0]), bool(p.ignore_collision[0]),
            vector(p.coarse_position))

