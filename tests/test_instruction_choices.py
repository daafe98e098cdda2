"""``scripts/colosseum_instruction_choices.py`` reads the option a rollout went for off its per-step poses: records
made to go for each option of a real scene (state only) are read back as that option."""
from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import tasks.envs  # noqa: F401  (registers the task pack)

REPO = Path(__file__).resolve().parents[1]
SEED = 610_300  # a debugging seed


@pytest.fixture(scope="module")
def choices():
    spec = importlib.util.spec_from_file_location("colosseum_instruction_choices",
                                                  REPO / "scripts" / "colosseum_instruction_choices.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def step(xyz, gripper_open: bool) -> dict:
    return {"position": [float(v) for v in xyz], "gripper_open": gripper_open}


@pytest.fixture(scope="module")
def envs():
    made: dict[str, gym.Env] = {}
    yield made
    for env in made.values():
        env.close()


def scene(envs: dict, task: str, variation: int):
    """The task's scene of ``SEED`` in ``variation`` (one env per task, reset)."""
    if task not in envs:
        envs[task] = gym.make(task, obs_mode="state", render_backend="none")
    env = envs[task]
    env.reset(seed=SEED, options={"variation": variation})
    return env


def test_the_push_direction_names_the_colour_lying_there(choices, envs):
    from tasks.colosseum.slide_block_to_color_target import DIRECTIONS

    for k in range(4):
        env = scene(envs, "SlideBlockToColorTarget-v1", 0)
        base = env.unwrapped
        direction = np.array(DIRECTIONS[int(base._direction[0, k])])
        block = base.block.pose.p[0, :2].numpy()
        steps = [step([*block, 0.17], False), step([*(block - 0.06 * direction), 0.025], False),
                 step([*(block + 0.12 * direction), 0.025], False), step([*(block + 0.12 * direction), 0.15], False)]
        chosen, label = choices.slide_block_choice(base, steps)
        assert chosen == k and label in {"+x", "+y", "-x", "-y"}


def test_the_pull_ends_over_the_target_it_names_and_later_wandering_does_not_count(choices, envs):
    for k in range(3):
        env = scene(envs, "ReachAndDrag-v1", 0)
        base = env.unwrapped
        target_y = base.targets[k].pose.p[0, 1].item()
        steps = [step([-0.08, 0.23, 0.12], True), step([-0.08, 0.23, 0.013], False), step([0.15, 0.0, 0.14], False),
                 step([0.15, 0.0, 0.02], False), step([-0.03, target_y + 0.015, 0.02], False),
                 step([-0.09, -0.3, 0.15], False)]
        chosen, label = choices.reach_and_drag_choice(base, steps)
        assert chosen == k and label in {"-y", "centre", "+y"}


def test_the_release_names_the_compartment_under_it(choices, envs, tmp_path, capsys):
    for k in range(3):
        env = scene(envs, "PlaceWineAtRackLocation-v1", k)
        base = env.unwrapped
        bottle, cell = base.bottle.pose.p[0].numpy(), base.cell_center()[0].numpy()
        steps = [step([*bottle[:2], 0.37], True), step([*bottle[:2], 0.25], False), step([*cell[:2], 0.40], False),
                 step([*cell[:2], 0.27], True), step([*cell[:2], 0.36], True)]
        chosen, name, (from_start, from_named) = choices.place_wine_choice(base, steps)
        assert (chosen, name) == (k, ("left", "middle", "right")[k])
        assert from_named == pytest.approx(0.0, abs=1e-6) and from_start == pytest.approx(abs(cell[1] - bottle[1]))
        record = tmp_path / "PlaceWineAtRackLocation-v1" / f"seed_{k}.json"
        record.parent.mkdir(exist_ok=True)
        record.write_text(json.dumps({"result": {"seed": SEED, "variation": k, "steps": steps}}))
    assert choices.main([f"eval_dir={tmp_path}"]) == 0
    out = capsys.readouterr().out
    assert "PlaceWineAtRackLocation-v1: the named target chosen in 3/3 (chance 1.0/3)" in out
    assert "left 1, middle 1, right 1" in out and "0.0 cm from the named compartment's centre" in out
