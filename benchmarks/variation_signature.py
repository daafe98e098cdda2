"""How much of the variation a memoryless policy could read off the state it decides from.

    python -m benchmarks.variation_signature [--tasks ID ...] [--seeds 8] [--seed-start 0]
    python -m benchmarks.variation_signature --checkpoint runs/memorybench/ReopenDrawer-v1/stage1/checkpoints/last.pt \
        --tasks ReopenDrawer-v1 --seeds 4     # closed loop: a memoryless policy's own decision states

For every MemoryBench task, the demonstrator runs every variation of ``--seeds`` seeds (state only); with
``--checkpoint`` the policy runs them closed loop (``eval.rollout``) and its decision observation is the one its
first post-cue decision was predicted from (``closed_loop_decision``; episodes that never decide are counted). At the
observation the first memory decision is predicted from (the keyframe before the first motion whose goal depends
on the variation), it records the state a policy sees through its cameras and proprio: the pose of every object
(objects that look alike, RearrangeBlock's two blocks, as a set), the joints of the other articulations (drawers,
the button) and the robot's joints. It prints, per task,

* the leave-one-seed-out accuracy of a nearest-centroid classifier of the variation, next to chance, on the
  features whose per-variation means spread by at least ``--floor`` (mm, degrees, mrad; standardized, a 1e-6
  difference would otherwise be decisive). It says whether the state carries a trace of the variation above that
  floor, the same from seed to seed: an upper bound on what a memoryless policy could use, not a prediction
  (SAM2Act used a 0.3 mm / 1 degree trace on PutBlockBack's earlier demos, not a 0.2 mm one on RearrangeBlock's);
* the features whose per-variation means differ most against their spread within a variation: what the trace is.

Training seeds by default (from 0); nothing here is tuned on test seeds. Numbers, no assertions.
"""
from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
import torch
from tqdm import tqdm

import tasks  # noqa: F401  (registers the task pack)
from sam2act_ms.data.episode import Keyframes
from sam2act_ms.data.seeds import TRAIN_SEED_START
from sam2act_ms.geometry.rotation import quaternion_to_euler_xyz
from tasks.memorybench import MEMORYBENCH_TASKS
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


def collect_closed_loop(env_id: str, seeds: list[int], checkpoint: str,
                        max_keyframes: int) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, dict]:
    """A trained policy's closed-loop decision states (the observation its first post-cue decision was predicted
    from, ``eval.rollout.closed_loop_decision``): (feature groups, variation, seed, {outcome: count}). Episodes
    that never reach a decision are counted, not used."""
    from eval.rollout import Rollout
    from sam2act_ms.models.checkpoint import load_policy

    policy, info = load_policy(checkpoint, torch.device("cpu"))
    rollout = Rollout(env_id, int(info["data"].get("image_size", 128)))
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


def nearest_centroid_accuracy(x: np.ndarray, y: np.ndarray, groups: np.ndarray) -> float:
    """Leave-one-group-out accuracy of the nearest (standardized) class centroid."""
    keep = x.std(0) > 1e-9
    z = (x[:, keep] - x[:, keep].mean(0)) / x[:, keep].std(0)
    classes = np.unique(y)
    correct = 0
    for g in np.unique(groups):
        train, test = groups != g, groups == g
        centroids = np.stack([z[train & (y == c)].mean(0) for c in classes])
        predicted = classes[np.argmin(((z[test][:, None] - centroids[None]) ** 2).sum(-1), axis=1)]
        correct += int((predicted == y[test]).sum())
    return correct / len(y)


def feature_stats(groups: dict[str, np.ndarray], y: np.ndarray) -> list[tuple[str, np.ndarray, float, float]]:
    """(feature, column, spread of the per-variation means, pooled within-variation std) for every feature."""
    classes = np.unique(y)
    stats = []
    for name, values in groups.items():
        for i in range(values.shape[1]):
            column = values[:, i]
            means = np.array([column[y == c].mean() for c in classes])
            within = float(np.sqrt(np.mean([column[y == c].var() for c in classes])))
            stats.append((f"{name}[{i}]", column, float(np.ptp(means)), within))
    return stats


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(MEMORYBENCH_TASKS), choices=list(MEMORYBENCH_TASKS))
    parser.add_argument("--seeds", type=int, default=8, help="seeds per task (at least 2)")
    parser.add_argument("--seed-start", type=int, default=TRAIN_SEED_START)
    parser.add_argument("--top", type=int, default=5, help="features listed per task")
    parser.add_argument("--floor", type=float, default=0.05,
                        help="use and list only features whose per-variation means spread by this much (mm, deg, mrad)")
    parser.add_argument("--checkpoint", default=None,
                        help="a trained (memoryless) policy: its closed-loop decision states instead of the demos'")
    parser.add_argument("--max-keyframes", type=int, default=25, help="with --checkpoint: steps per episode")
    args = parser.parse_args(argv)
    if args.seeds < 2:
        parser.error(f"--seeds must be at least 2 (leave-one-seed-out), got {args.seeds}")
    seeds = list(range(args.seed_start, args.seed_start + args.seeds))
    lines = ["| task | demos | nearest-centroid accuracy (chance) | largest per-variation differences: spread of "
             "the means / std within a variation |", "|---|---|---|---|"]
    for env_id in args.tasks:
        outcomes = ""
        if args.checkpoint:
            groups, y, seed_of, counts = collect_closed_loop(env_id, seeds, args.checkpoint, args.max_keyframes)
            outcomes = " (decisions " + ", ".join(f"{k}: {n}" for k, n in sorted(counts.items())) + ")"
        else:
            groups, y, seed_of = collect(env_id, seeds)
        if len(np.unique(seed_of)) < 2:
            lines.append(f"| {env_id} | {len(y)}{outcomes} | – (decisions on fewer than 2 seeds) | |")
            continue
        visible = [row for row in feature_stats(groups, y) if row[2] >= args.floor]
        chance = 1.0 / len(np.unique(y))
        accuracy = (f"{nearest_centroid_accuracy(np.stack([row[1] for row in visible], 1), y, seed_of):.2f}"
                    if visible else "– (no feature above the floor)")
        visible.sort(key=lambda row: row[2] / (row[3] + 1e-9), reverse=True)
        top = "; ".join(f"{name} {spread:.3g} / {within:.3g}" for name, _, spread, within in visible[:args.top])
        lines.append(f"| {env_id} | {len(y)}{outcomes} | {accuracy} ({chance:.2f}) | {top} |")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
