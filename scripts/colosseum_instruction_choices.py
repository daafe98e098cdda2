"""Which option a policy went for on the Colosseum tasks whose instruction names one of several targets, read from
the per-step records of a closed-loop evaluation.

    python scripts/colosseum_instruction_choices.py eval_dir=runs/colosseum/eval/none

For each episode record (``<eval_dir>/<task>/seed_*.json``) the scene is reset to the episode's seed and variation
(state only, no rendering) and the option the policy's motion chose is read off its predicted poses:

* SlideBlockToColorTarget: the push (the move after the gripper first goes below 5 cm) points at one of the four
  targets (the largest projection on their directions);
* ReachAndDrag: the pull after the furthest-forward gripper pose ends over one of the three targets (the nearest
  in y: the stick's end drags the cube along x);
* PlaceWineAtRackLocation: the bottle is released (the first pose that opens the gripper after a grasp) over one of
  the rack's three compartments (the nearest centre), and the release's y is set beside the bottle's start.

Prints a Markdown table per task: how often the chosen option was the named one, against chance, and how often
each option was chosen. A policy that does not read the instruction goes for one option whatever it names.
"""
from __future__ import annotations

import json
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sam2act_ms.utils.cli import InputError, command_name, input_errors, parse_command, setting

PROG = "scripts/colosseum_instruction_choices.py"
TASKS = ("SlideBlockToColorTarget-v1", "ReachAndDrag-v1", "PlaceWineAtRackLocation-v1")


@dataclass
class ChoicesConfig:
    eval_dir: str = setting(help="one setting's folder of a python -m eval out (e.g. runs/colosseum/eval/none)")

    def check(self) -> None:
        if not any((Path(self.eval_dir) / task).is_dir() for task in TASKS):
            raise InputError(f"eval_dir={self.eval_dir!r} has no folder of {', '.join(TASKS)}")


def slide_block_choice(env, steps: list[dict]) -> tuple[int, str]:
    """(the colour pushed towards, its direction from the block)."""
    from tasks.colosseum.slide_block_to_color_target import DIRECTIONS

    low = next(i for i, s in enumerate(steps) if s["position"][2] < 0.05)
    push = np.subtract(steps[min(low + 1, len(steps) - 1)]["position"][:2], steps[low]["position"][:2])
    direction = int(np.argmax([push @ np.array(d) for d in DIRECTIONS]))
    label = {(1.0, 0.0): "+x", (0.0, 1.0): "+y", (-1.0, 0.0): "-x", (0.0, -1.0): "-y"}[DIRECTIONS[direction]]
    return env._direction[0].tolist().index(direction), label  # colour k lies in direction _direction[k]


def reach_and_drag_choice(env, steps: list[dict]) -> tuple[int, str]:
    """(the colour dragged onto, its place in the row: -y, centre, +y)."""
    x = np.array([s["position"][0] for s in steps])
    forward = int(np.flatnonzero(x >= x.max() - 0.01)[-1])  # lowered beyond the cube
    end = min(forward + 1, len(steps) - 1)  # the pull: one keyframe, as the demos'
    targets_y = np.array([t.pose.p[0, 1].item() for t in env.targets])
    choice = int(np.argmin(np.abs(targets_y - steps[end]["position"][1])))
    return choice, ("-y", "centre", "+y")[int(np.argsort(np.argsort(targets_y))[choice])]


def place_wine_choice(env, steps: list[dict]) -> tuple[int, str, tuple[float, float]]:
    """(the compartment, its name, (|release y - the bottle's start y|, the release's xy distance from the named
    compartment's centre) in m)."""
    from tasks.colosseum.place_wine_at_rack_location import CELL, WALL

    start_y = env.bottle.pose.p[0, 1].item()
    release = next((s for i, s in enumerate(steps) if i and s["gripper_open"] and not steps[i - 1]["gripper_open"]),
                   steps[-1])
    scale = env.object_scale("rack")
    rack = env.rack.pose.p[0].numpy()
    cells = [rack[:2] + np.array([0.0, (1 - k) * (CELL + WALL) * scale]) for k in range(3)]
    chosen = int(np.argmin([np.linalg.norm(np.subtract(release["position"][:2], c)) for c in cells]))
    named = env.cell_center()[0, :2].numpy()
    return chosen, env.VARIATION_NAMES[chosen], (abs(release["position"][1] - start_y),
                                                 float(np.linalg.norm(np.subtract(release["position"][:2], named))))


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, ChoicesConfig, argv)
    with input_errors(command_name(PROG)):
        import gymnasium as gym

        import tasks.envs  # noqa: F401  (registers the task pack)

        for task in TASKS:
            records = sorted((Path(config.eval_dir) / task).glob("seed_*.json"))
            if not records:
                continue
            env = gym.make(task, obs_mode="state", render_backend="none")
            places, right, offsets = Counter(), 0, []
            for path in records:
                result = json.loads(path.read_text())["result"]
                env.reset(seed=result["seed"], options={"reconfigure": True, "variation": result["variation"]})
                base = env.unwrapped
                if task == TASKS[0]:
                    choice, place = slide_block_choice(base, result["steps"])
                    where = "the direction pushed (from the block)"
                elif task == TASKS[1]:
                    choice, place = reach_and_drag_choice(base, result["steps"])
                    where = "the target dragged onto (its place in the row)"
                else:
                    choice, place, offset = place_wine_choice(base, result["steps"])
                    where = "the compartment released over"
                    offsets.append(offset)
                places[place] += 1
                right += choice == result["variation"]
            n, options = len(records), len(base.VARIATION_NAMES)
            env.close()
            print(f"\n{task}: the named target chosen in {right}/{n} (chance {n / options:.1f}/{n}); {where}: "
                  + ", ".join(f"{place} {count}" for place, count in sorted(places.items())))
            if offsets:
                from_start, from_named = np.median(offsets, axis=0) * 100
                print(f"  medians: the release's y {from_start:.1f} cm from the bottle's start y, the release "
                      f"{from_named:.1f} cm from the named compartment's centre (success: within 3 cm)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
