"""The states ``python -m benchmarks.variation_signature`` compares: at the observation the first memory decision is
predicted from, the pose of every object, the other articulations' joints and the robot's joints, of the
demonstrators' runs (:func:`collect`) or of a trained policy's closed-loop rollouts (:func:`collect_closed_loop`)."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from tqdm import tqdm

import tasks.envs  # noqa: F401  (registers the task pack)
from sam2act_ms.data.episode import Keyframes
from sam2act_ms.geometry.rotation import quaternion_to_euler_xyz
from tasks.recording.recorder import DemoRecorder
from tasks.solvers.registry import get_demonstrator


def decision_state(traj, keyframes: Keyframes) -> int:
    """State index of the observation the first memory decision is predicted from."""
    decisions = np.flatnonzero(keyframes.memory_decision)
    if not len(decisions):
        raise ValueError(f"seed {traj.seed}: no memory decision in the demo")
    first = int(decisions[0])
    return 0 if first == 0 else int(keyframes.index[first - 1])


# Objects a camera cannot tell apart (same shape and colour): compared as a set, sorted by y (as the memory-property
# test does), so that which one is which does not count as a difference.
LOOK_ALIKE = {"RearrangeBlock-v1": ("patch_block", "center_block")}


def features(env_id: str, state: dict) -> dict[str, np.ndarray]:
    """Named feature groups of one env state (``get_state_dict()`` as numpy, batch of one): every actor's position
    (mm) and orientation (deg), every other articulation's joints (mm or mrad: drawers, the button) and the robot's
    joints (mrad)."""
    actors = {name: np.asarray(pose[0][:7], dtype=float) for name, pose in state.get("actors", {}).items()}
    alike = [name for name in LOOK_ALIKE.get(env_id, ()) if name in actors]
    for k, pose in enumerate(sorted((actors.pop(name) for name in alike), key=lambda pose: (pose[1], pose[0]))):
        actors[f"look-alike {k} (by y)"] = pose
    out = {}
    for name, pose in actors.items():
        out[f"{name} xyz mm"] = pose[:3] * 1000.0
        out[f"{name} rot deg"] = np.degrees(quaternion_to_euler_xyz(torch.from_numpy(pose[3:7])).numpy())
    for name, row in state.get("articulations", {}).items():
        row = np.asarray(row[0], dtype=float)
        dof = (len(row) - 13) // 2  # root pose (7) and velocities (6), then qpos and qvel
        if dof > 0:
            out["robot joints mrad" if name == "panda" else f"{name} joints"] = row[13:13 + dof] * 1000.0
    return out


def collect(env_id: str, seeds: list[int]) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """The demonstrators' decision states: (feature groups (N, D), variation (N,), seed (N,))."""
    env = DemoRecorder(gym.make(env_id, obs_mode="state_dict", render_backend="none", control_mode="pd_joint_pos"))
    solve = get_demonstrator(env_id)
    variations = env.unwrapped.NUM_VARIATIONS
    rows: dict[str, list[np.ndarray]] = {}
    labels, seed_of = [], []
    for seed in tqdm(seeds, desc=env_id, unit="seed"):
        for v in range(variations):
            if not solve(env, seed, v):
                continue
            traj = env.trajectory()
            t = decision_state(traj, Keyframes.from_trajectory(traj))
            for name, value in features(env_id, traj.state(t)).items():
                rows.setdefault(name, []).append(value)
            labels.append(v)
            seed_of.append(seed)
    env.close()
    return {k: np.stack(v) for k, v in rows.items()}, np.asarray(labels), np.asarray(seed_of)


def collect_closed_loop(env_id: str, seeds: list[int], policy, image_size: int,
                        max_keyframes: int) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, dict]:
    """A trained policy's closed-loop decision states (the observation its first post-cue decision was predicted
    from, ``eval.rollout.closed_loop_decision``), its cameras ``image_size`` pixels wide: (feature groups,
    variation, seed, {outcome: count}). Episodes that never reach a decision are counted, not used."""
    from eval.rollout import Rollout

    rollout = Rollout(env_id, image_size)
    rows: dict[str, list[np.ndarray]] = {}
    labels, seed_of, outcomes = [], [], {}
    for seed in tqdm(seeds, desc=f"{env_id} closed loop", unit="seed"):
        for v in range(rollout.physics.unwrapped.NUM_VARIATIONS):
            states: list[dict] = []
            result = rollout.run(policy, seed, max_keyframes, variation=v, states=states)
            decision = result.closed_loop_decision
            outcomes[decision["outcome"]] = outcomes.get(decision["outcome"], 0) + 1
            if decision["step"] is None:
                continue
            for name, value in features(env_id, states[decision["step"] - 1]).items():
                rows.setdefault(name, []).append(value)
            labels.append(v)
            seed_of.append(seed)
    rollout.close()
    return {k: np.stack(v) for k, v in rows.items()}, np.asarray(labels), np.asarray(seed_of), outcomes
