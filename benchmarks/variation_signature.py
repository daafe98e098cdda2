"""How much of the variation a memoryless policy could read off the state it decides from.

    python -m benchmarks.variation_signature [tasks=ReopenDrawer-v1,PutBlockBack-v1] [episodes=8] [seed_start=0]
    python -m benchmarks.variation_signature tasks=ReopenDrawer-v1 episodes=4 \\
        checkpoint=runs/memorybench/ReopenDrawer-v1/stage1/checkpoints/last.pt   # closed loop: its decision states

For every MemoryBench task, the demonstrator runs every variation of ``episodes`` seeds (state only); with
``checkpoint`` the policy runs them closed loop (``eval.rollout``) and its decision observation is the one its
first post-cue decision was predicted from (``closed_loop_decision``; episodes that never decide are counted). At the
observation the first memory decision is predicted from (the keyframe before the first motion whose goal depends
on the variation), it records the state a policy sees through its cameras and proprio: the pose of every object
(objects that look alike, RearrangeBlock's two blocks, as a set), the joints of the other articulations (drawers,
the button) and the robot's joints. It prints, per task,

* the leave-one-seed-out accuracy of a nearest-centroid classifier of the variation, next to chance, on the
  features whose per-variation means spread by at least ``floor`` (mm, degrees, mrad; standardized, a 1e-6
  difference would otherwise be decisive). It says whether the state carries a trace of the variation above that
  floor, the same from seed to seed: an upper bound on what a memoryless policy could use, not a prediction
  (SAM2Act used a 0.3 mm / 1 degree trace on PutBlockBack's earlier demos, not a 0.2 mm one on RearrangeBlock's);
* the features whose per-variation means differ most against their spread within a variation: what the trace is.

Training seeds by default (from 0); nothing here is tuned on test seeds. Numbers, no assertions.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from sam2act_ms.data.seeds import TRAIN_SEED_START
from sam2act_ms.data.task_ids import MEMORYBENCH_TASKS
from sam2act_ms.utils.cli import at_least, check_input_file, command_name, input_errors, one_of, parse_command, setting

PROG = "benchmarks.variation_signature"


@dataclass
class VariationSignatureConfig:
    tasks: list[str] = setting(factory=lambda: list(MEMORYBENCH_TASKS), help="MemoryBench tasks")
    episodes: int = setting(8, help="seeds per task, each run in every variation (at least 2: leave-one-seed-out)")
    seed_start: int = setting(TRAIN_SEED_START, help="first seed (training seeds by default)")
    top: int = setting(5, help="features listed per task")
    floor: float = setting(0.05, help="use and list only features whose per-variation means spread by this much "
                                      "(mm, deg, mrad)")
    checkpoint: str | None = setting(None, help="a trained (memoryless) policy: its closed-loop decision states "
                                                "instead of the demos' (null: the demonstrators')")
    max_keyframes: int = setting(25, help="with a checkpoint: keyframe steps per episode")

    def check(self) -> None:
        for task in self.tasks:
            one_of("tasks", task, MEMORYBENCH_TASKS)
        at_least("episodes", self.episodes, 2)
        at_least("seed_start", self.seed_start, 0)
        at_least("top", self.top, 1)
        at_least("floor", self.floor, 0)
        at_least("max_keyframes", self.max_keyframes, 1)
        if self.checkpoint is not None:
            check_input_file(self.checkpoint, "checkpoint")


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


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, VariationSignatureConfig, argv)
    policy = None
    if config.checkpoint is not None:
        import torch

        from sam2act_ms.models.checkpoint import load_policy

        with input_errors(command_name(PROG)):
            policy, info = load_policy(config.checkpoint, torch.device("cpu"))
        image_size = int(info["data"].get("image_size", 128))
    from benchmarks.decision_states import collect, collect_closed_loop

    seeds = list(range(config.seed_start, config.seed_start + config.episodes))
    lines = ["| task | demos | nearest-centroid accuracy (chance) | largest per-variation differences: spread of "
             "the means / std within a variation |", "|---|---|---|---|"]
    for env_id in config.tasks:
        outcomes = ""
        if policy is not None:
            groups, y, seed_of, counts = collect_closed_loop(env_id, seeds, policy, image_size, config.max_keyframes)
            outcomes = " (decisions " + ", ".join(f"{k}: {n}" for k, n in sorted(counts.items())) + ")"
        else:
            groups, y, seed_of = collect(env_id, seeds)
        if len(np.unique(seed_of)) < 2:
            lines.append(f"| {env_id} | {len(y)}{outcomes} | – (decisions on fewer than 2 seeds) | |")
            continue
        visible = [row for row in feature_stats(groups, y) if row[2] >= config.floor]
        chance = 1.0 / len(np.unique(y))
        accuracy = (f"{nearest_centroid_accuracy(np.stack([row[1] for row in visible], 1), y, seed_of):.2f}"
                    if visible else "– (no feature above the floor)")
        visible.sort(key=lambda row: row[2] / (row[3] + 1e-9), reverse=True)
        top = "; ".join(f"{name} {spread:.3g} / {within:.3g}" for name, _, spread, within in visible[:config.top])
        lines.append(f"| {env_id} | {len(y)}{outcomes} | {accuracy} ({chance:.2f}) | {top} |")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
