"""MemoryBench tasks: registration, variations, instructions, cameras, latched subgoals, demonstrators, and the
memory property (after the cue the variations look the same; before it they do not)."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

import tasks
from tasks.demonstrators.common import REST_QPOS
from tasks.demos.registry import get_demonstrator
from tasks.memorybench import CAMERA_NAMES, MEMORYBENCH_TASKS
from tasks.memorybench.base import CueStateCapture

NUM_VARIATIONS = {"ReopenDrawer-v1": 3, "PutBlockBack-v1": 4, "RearrangeBlock-v1": 2}
ANSWER_WORDS = ("bottom", "middle", "top", "red", "green", "blue", "yellow", "left", "right", "first", "second")


def make_state_env(env_id: str):
    return gym.make(env_id, obs_mode="none", render_backend="none", control_mode="pd_joint_pos")


@pytest.fixture(scope="module", params=MEMORYBENCH_TASKS)
def state_env(request):
    env = make_state_env(request.param)
    yield request.param, env
    env.close()


def test_registry_lists_the_three_tasks():
    assert set(tasks.TASKS) == set(NUM_VARIATIONS)
    for env_id in NUM_VARIATIONS:
        assert env_id in gym.registry


def test_variations_count_choice_and_info(state_env):
    env_id, env = state_env
    u = env.unwrapped
    assert u.num_variations == NUM_VARIATIONS[env_id]
    for k in range(u.num_variations):
        _, info = env.reset(seed=3, options={"variation": k})
        assert int(info["variation"][0]) == k
    drawn = {int(env.reset(seed=s)[1]["variation"][0]) for s in range(40)}
    assert drawn == set(range(u.num_variations)), "seeds should reach every variation"
    first = int(env.reset(seed=11)[1]["variation"][0])
    assert int(env.reset(seed=11)[1]["variation"][0]) == first


@pytest.mark.parametrize("bad", [-1, 99, 1.5])
def test_variation_out_of_range_names_the_allowed_range(state_env, bad):
    env_id, env = state_env
    with pytest.raises(ValueError, match=rf"0\.\.{NUM_VARIATIONS[env_id] - 1}"):
        env.reset(seed=0, options={"variation": bad})


def test_instruction_is_fixed_and_never_names_the_answer(state_env):
    _, env = state_env
    seen = set()
    for k in range(env.unwrapped.num_variations):
        env.reset(seed=0, options={"variation": k})
        seen.add(env.unwrapped.instruction)
    assert len(seen) == 1
    text = seen.pop().lower()
    assert not any(f" {w} " in f" {text} " for w in ANSWER_WORDS)


def test_unknown_task_id_lists_registered_tasks():
    with pytest.raises(ValueError, match="ReopenDrawer-v1"):
        get_demonstrator("NoSuchTask-v0")


def test_a_button_press_shorter_than_a_control_step_is_latched():
    env = make_state_env("PutBlockBack-v1")
    env.reset(seed=0)
    u = env.unwrapped
    # Just past the 3 mm threshold: the spring lifts the cap back above it within the first physics sub-steps.
    u.button.set_qpos(torch.tensor([[-0.0045]]))
    env.step(np.r_[u.agent.robot.get_qpos()[0, :7].numpy(), 1.0])
    assert not bool(u.button_pressed_now()[0]), "the cap should have sprung back by the end of the control step"
    assert bool(u.evaluate()["button_pressed"][0])
    env.reset(seed=0)
    assert not bool(u.evaluate()["button_pressed"][0]), "flags reset at episode start"
    env.close()


def test_reopen_drawer_subgoals_only_count_in_order():
    env = make_state_env("ReopenDrawer-v1")
    env.reset(seed=0, options={"variation": 1})
    u = env.unwrapped
    hold = np.r_[REST_QPOS, 1.0]
    u.button.set_qpos(torch.tensor([[-0.012]]))  # press before closing: must not count
    for _ in range(5):  # let the spring bring the cap back up
        env.step(hold)
    assert not bool(u.button_pressed_now()[0])
    flags = u.evaluate()
    assert not bool(flags["button_pressed"][0]) and not bool(flags["closed"][0])
    u.cabinet.set_qpos(torch.tensor([[0.0, 0.0, 0.0]]))
    env.step(hold)
    assert bool(u.evaluate()["closed"][0]) and not bool(u.evaluate()["button_pressed"][0])
    u.button.set_qpos(torch.tensor([[-0.012]]))
    env.step(hold)
    u.cabinet.set_qpos(torch.tensor([[0.0, 0.2, 0.0]]))
    env.step(hold)
    flags = u.evaluate()
    assert all(bool(flags[k][0]) for k in ("closed", "button_pressed", "reopened", "success"))
    env.close()


def test_open_drawer_stays_open_while_the_robot_rests():
    """The scene does not start in contact: an arm held at its rest pose leaves the open drawer where it is."""
    env = make_state_env("ReopenDrawer-v1")
    for k in range(NUM_VARIATIONS["ReopenDrawer-v1"]):
        env.reset(seed=0, options={"variation": k})
        for _ in range(25):
            env.step(np.r_[REST_QPOS, 1.0])
        q = env.unwrapped.drawer_qpos()[0].numpy()
        assert q[k] > 0.19 and np.delete(q, k).max() < 0.01, (k, q)
    env.close()


@pytest.mark.parametrize("env_id", MEMORYBENCH_TASKS)
def test_demonstrator_solves_two_seeds(env_id):
    env = make_state_env(env_id)
    solve = get_demonstrator(env_id)
    assert all(solve(env, seed, None) for seed in (100, 101))
    env.close()


def _scene_signature(env_id: str, u) -> np.ndarray:
    """What the scene looks like apart from the robot: drawer openings, or block positions (order-free)."""
    if env_id == "ReopenDrawer-v1":
        return u.drawer_qpos()[0].numpy()
    if env_id == "PutBlockBack-v1":
        return u.block.pose.p[0, :2].numpy()
    blocks = sorted([tuple(u.patch_block.pose.p[0, :2].numpy()), tuple(u.center_block.pose.p[0, :2].numpy())])
    return np.asarray(blocks).reshape(-1)


def _render_static_cameras(render_env, state: dict) -> np.ndarray:
    """RGB of the four static cameras for ``state``, with the robot moved to the same rest pose."""
    u = render_env.unwrapped
    u.set_state_dict(state)
    u.agent.robot.set_qpos(torch.as_tensor(np.r_[REST_QPOS, 0.04, 0.04], dtype=torch.float32)[None])
    obs = u.get_obs()
    return np.stack([obs["sensor_data"][c]["rgb"][0].numpy() for c in CAMERA_NAMES if c != "wrist"]).astype(float)


@pytest.mark.render
@pytest.mark.parametrize("env_id", MEMORYBENCH_TASKS)
def test_variations_look_identical_after_the_button_and_differ_before(env_id):
    """The non-Markov property: observations after the cue carry no trace of the variation."""
    env = CueStateCapture(make_state_env(env_id))
    solve = get_demonstrator(env_id)
    before, after, signatures_before, signatures_after = [], [], [], []
    for k in range(NUM_VARIATIONS[env_id]):
        assert solve(env, 7, k)
        u = env.unwrapped
        for state, signatures, store in ((env.states["start"], signatures_before, before),
                                              (env.states["press"], signatures_after, after)):
            u.set_state_dict(state)
            signatures.append(_scene_signature(env_id, u))
            store.append(state)
    env.close()

    spread_before = np.ptp(np.stack(signatures_before), axis=0).max()
    spread_after = np.ptp(np.stack(signatures_after), axis=0).max()
    assert spread_before > 0.1, "variations should differ before the cue"
    assert spread_after < 0.012, f"scene state after the cue still differs by {spread_after:.4f} m"

    render_env = gym.make(env_id, obs_mode="rgb+depth", render_backend="cpu", control_mode="pd_joint_pos")
    render_env.reset(seed=7, options={"variation": 0})
    images_before = [_render_static_cameras(render_env, s) for s in before]
    images_after = [_render_static_cameras(render_env, s) for s in after]
    render_env.close()
    changed_before = max(_changed_pixels(a, images_before[0]) for a in images_before[1:])
    changed_after = max(_changed_pixels(a, images_after[0]) for a in images_after[1:])
    assert changed_before > 40, f"renders before the cue should differ ({changed_before} pixels changed)"
    assert changed_after < 0.2 * changed_before, (changed_before, changed_after)


def _changed_pixels(a: np.ndarray, b: np.ndarray, threshold: float = 40.0) -> int:
    """Pixels (over all cameras) whose colour differs by more than ``threshold`` in some channel."""
    return int((np.abs(a - b).max(axis=-1) > threshold).sum())
