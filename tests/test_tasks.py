"""MemoryBench tasks: registration, variations, instructions, cameras, latched subgoals, demonstrators, and the
memory property (after the cue the variations look the same; before it they do not)."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

import tasks.envs  # noqa: F401  (registers the task pack)
from sam2act_ms.data.episode import Keyframes, map_nested
from tasks.recording.recorder import DemoRecorder
from tasks.planner import REST_QPOS
from tasks.solvers.registry import get_demonstrator
from tasks.base import balanced_variation
from tasks.memorybench import MEMORYBENCH_TASKS
from tasks.memorybench.base import CAMERA_NAMES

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
    assert set(tasks.MEMORYBENCH_TASKS) == set(NUM_VARIATIONS)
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


def test_consecutive_seeds_cover_the_variations_evenly(state_env):
    """30 consecutive test seeds: tasks.generate / eval cycle the variations exactly; a plain reset(seed) draws them
    from a seed-keyed generator, not from the episode RNG's correlated first draw (1,000,000-1,000,009 gave
    ReopenDrawer variation 2 nine times)."""
    env_id, env = state_env
    v = NUM_VARIATIONS[env_id]
    seeds = range(1_000_000, 1_000_030)
    cycled = np.bincount([balanced_variation(s, v) for s in seeds], minlength=v)
    assert cycled.max() - cycled.min() <= 1 and cycled.sum() == 30  # 10 each of 3, 8/8/7/7 of 4, 15 each of 2
    drawn = np.bincount([int(env.reset(seed=s)[1]["variation"][0]) for s in seeds], minlength=v)
    assert drawn.min() >= 30 / v / 2, drawn  # well mixed: no variation starved (binomial, not exact)
    first_ten = np.bincount([int(env.reset(seed=s)[1]["variation"][0]) for s in seeds[:10]], minlength=v)
    assert first_ten.max() <= 7, first_ten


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


CUE_SEEDS = (7, 31, 2024, 5150, 424242)  # 5150 and 424242 flipped the wrist at the press before the fix
QUICK_CUE_SEEDS = (5150,)  # what `make test` checks; `make test-slow` runs all of CUE_SEEDS (about 5 min a task)


@pytest.fixture(scope="module", params=[pytest.param((task, QUICK_CUE_SEEDS), id=task) for task in MEMORYBENCH_TASKS]
                + [pytest.param((task, CUE_SEEDS), id=f"{task}-5seeds", marks=pytest.mark.slow)
                   for task in MEMORYBENCH_TASKS])
def cue_demos(request):
    """Every variation of each seed (QUICK_CUE_SEEDS, or CUE_SEEDS in ``make test-slow``), demonstrated and
    recorded -> (env_id, {seed: [(trajectory, keyframes) per variation]})."""
    env_id, seeds = request.param
    env = DemoRecorder(gym.make(env_id, obs_mode="state_dict", render_backend="none", control_mode="pd_joint_pos"))
    solve = get_demonstrator(env_id)
    demos = {}
    for seed in seeds:
        demos[seed] = []
        for k in range(NUM_VARIATIONS[env_id]):
            assert solve(env, seed, k), (env_id, seed, k)
            traj = env.trajectory()
            demos[seed].append((traj, Keyframes.from_trajectory(traj)))
    env.close()
    return env_id, demos


def _undecided_keyframes(traj, kf) -> np.ndarray:
    """Positions in ``kf`` of the observations after the cue from which the policy has not yet gone anywhere
    that depends on the variation: the first keyframe where the button press has latched, up to the one the
    first memory decision is predicted from."""
    cue = int(np.argmax(traj.info["button_pressed"][kf.index]))
    first_decision = int(np.argmax(kf.memory_decision))
    assert traj.info["button_pressed"][kf.index[cue]] and kf.memory_decision[first_decision]
    assert first_decision > cue, "the memory decisions come after the cue"
    return np.arange(cue, first_decision)


def test_the_robot_at_the_cue_is_the_same_in_every_variation(cue_demos):
    """A memoryless policy sees the arm in every camera and reads its proprio: from the cue until the memory
    decision neither may depend on the variation (the same keyframe count = proprio time; joints within 2e-3 rad,
    fingers within 0.1 mm: the arm settles on its target before going on, measured 1e-4 rad; before, the joints
    differed by up to 3e-3 rad between variations)."""
    env_id, demos = cue_demos
    for seed, runs in demos.items():
        undecided = [_undecided_keyframes(traj, kf) for traj, kf in runs]
        assert all(np.array_equal(u, undecided[0]) for u in undecided), (seed, undecided)
        for pos in undecided[0]:
            qpos = np.stack([traj.qpos[kf.index[pos]] for traj, kf in runs])
            spread = np.ptp(qpos, axis=0)
            assert spread[:7].max() < 2e-3 and spread[7:].max() < 1e-4, (env_id, seed, pos, spread)
    if env_id != "RearrangeBlock-v1":  # there the cue observation is the one the decision is made from
        assert all(len(_undecided_keyframes(*runs[0])) >= 2 for runs in demos.values())


def test_the_decision_targets_are_where_the_demonstrators_decide(cue_demos):
    """Closed-loop evaluation scores a policy's memory decision by the task's ``decision_targets`` (where the
    decision motions of each variation go): the demonstrators' first memory-decision keyframe lies within 1 cm of
    its own variation's, and every memory-decision keyframe is nearest its own variation's, farther than
    ``DECISION_RADIUS`` from any other's."""
    from eval.rollout import DECISION_RADIUS

    env_id, demos = cue_demos
    env = make_state_env(env_id)
    for seed, runs in demos.items():
        for variation, (traj, kf) in enumerate(runs):
            env.reset(**traj.reset_kwargs)
            targets = env.unwrapped.decision_targets()[0].numpy()  # (V, K, 3)
            decisions = kf.tcp_pose[kf.memory_decision, :3]
            distance = np.linalg.norm(targets[None] - decisions[:, None, None], axis=3).min(axis=2)  # (D, V)
            assert distance[0, variation] < 0.01, (env_id, seed, variation, distance[0])
            others = np.delete(distance, variation, axis=1)
            assert (distance.argmin(axis=1) == variation).all() and others.min() > DECISION_RADIUS, (
                env_id, seed, variation, distance)
    env.close()


def _scene_signature(env_id: str, u) -> np.ndarray:
    """What the scene looks like apart from the robot: drawer openings, or block positions (order-free)."""
    if env_id == "ReopenDrawer-v1":
        return u.drawer_qpos()[0].numpy()
    if env_id == "PutBlockBack-v1":
        return u.block.pose.p[0, :2].numpy()
    # Ordered by y, where the patches lie apart (their x agree, so a tie there would pair different blocks).
    blocks = sorted([u.patch_block.pose.p[0, :2].numpy(), u.center_block.pose.p[0, :2].numpy()], key=lambda p: p[1])
    return np.concatenate(blocks)


def _cue_state(traj, kf) -> dict:
    """The recorded state the first memory decision is predicted from (the last undecided keyframe)."""
    return traj.state(int(kf.index[_undecided_keyframes(traj, kf)[-1]]))


def _signature_spread(env_id: str, u, states) -> float:
    """The largest difference (m) between the scene signatures of ``states`` (set on the env ``u`` one by one)."""
    signatures = []
    for state in states:
        u.set_state_dict(map_nested(state, torch.from_numpy))
        signatures.append(_scene_signature(env_id, u))
    return float(np.ptp(np.stack(signatures), axis=0).max())


def test_the_scene_after_the_cue_is_the_same_to_the_millimetre(cue_demos):
    """The scene after the cue at the resolution a network can read (the fine view's pixels are 3.9 mm): the
    variations' scene states agree within 0.5 mm, not just the 1.2 cm the render test allows."""
    env_id, demos = cue_demos
    env = gym.make(env_id, obs_mode="state_dict", render_backend="none", control_mode="pd_joint_pos")
    for seed, runs in demos.items():
        env.reset(**runs[0][0].reset_kwargs)
        spread = _signature_spread(env_id, env.unwrapped, [_cue_state(traj, kf) for traj, kf in runs])
        assert spread < 0.0005, f"{env_id} seed {seed}: the scenes after the cue differ by {spread * 1000:.2f} mm"
    env.close()


def _render_static_cameras(render_env, state: dict) -> np.ndarray:
    """RGB of the four static cameras for ``state``, with the robot moved to the same rest pose (the robot itself
    is compared joint by joint in the test above)."""
    u = render_env.unwrapped
    u.set_state_dict(map_nested(state, torch.from_numpy))
    u.agent.robot.set_qpos(torch.as_tensor(np.r_[REST_QPOS, 0.04, 0.04], dtype=torch.float32)[None])
    obs = u.get_obs()
    return np.stack([obs["sensor_data"][c]["rgb"][0].numpy() for c in CAMERA_NAMES if c != "wrist"]).astype(float)


@pytest.mark.render
def test_variations_look_identical_after_the_cue_and_differ_before(cue_demos):
    """The non-Markov property: from the cue until the memory decision the scene state and its renders carry no
    trace of the variation; at the start they do."""
    env_id, demos = cue_demos
    render_env = gym.make(env_id, obs_mode="rgb+depth", render_backend="cpu", control_mode="pd_joint_pos")
    for seed, runs in demos.items():
        render_env.reset(**runs[0][0].reset_kwargs)
        u = render_env.unwrapped
        starts = [traj.state(0) for traj, _ in runs]
        cues = [_cue_state(traj, kf) for traj, kf in runs]
        spread = {when: _signature_spread(env_id, u, states) for when, states in (("start", starts), ("cue", cues))}
        assert spread["start"] > 0.1, "variations should differ before the cue"
        assert spread["cue"] < 0.012, f"seed {seed}: the scene after the cue differs by {spread['cue']:.4f} m"
        images_start = [_render_static_cameras(render_env, s) for s in starts]
        images_cue = [_render_static_cameras(render_env, s) for s in cues]
        changed_start = max(_changed_pixels(a, images_start[0]) for a in images_start[1:])
        changed_cue = max(_changed_pixels(a, images_cue[0]) for a in images_cue[1:])
        assert changed_start > 40, f"seed {seed}: renders before the cue should differ ({changed_start} pixels)"
        assert changed_cue < 0.2 * changed_start, (seed, changed_start, changed_cue)
    render_env.close()


def _changed_pixels(a: np.ndarray, b: np.ndarray, threshold: float = 40.0) -> int:
    """Pixels (over all cameras) whose colour differs by more than ``threshold`` in some channel."""
    return int((np.abs(a - b).max(axis=-1) > threshold).sum())


# ---------------------------------------------------------------------- the executor, not the demonstrator
def _keyframe_replay(env, traj, kf, rng: np.random.Generator) -> list[dict]:
    """Replays the demo's keyframe targets through ``KeyframeExecutor`` (what closed-loop evaluation runs) with the
    errors a policy makes before the cue, drawn from ``rng`` (so they differ between variations): free-space targets
    up to 1 cm off, the drawer pushed to 3-15 mm ajar instead of shut, the block set down up to 2 cm off its spot.
    -> the env state (numpy) at every observation: 0 at the reset, k + 1 at keyframe k."""
    from eval.rollout import KeyframeExecutor

    env.reset(**traj.reset_kwargs)
    executor = KeyframeExecutor(env)
    states = [map_nested(env.unwrapped.get_state_dict(), lambda x: x.cpu().numpy())]
    # Action j reaches keyframe j: the first from the reset state, then each keyframe's target.
    actions = [(kf.tcp_pose[0], kf.gripper_open[0], kf.ignore_collision[0])] + [
        (kf.target_pose[k], kf.target_gripper_open[k], kf.target_ignore_collision[k]) for k in range(len(kf) - 1)]
    cue = _undecided_keyframes(traj, kf)[0]
    grasp = int(np.argmax(~kf.gripper_open))  # the first keyframe with the hand closed: on the handle / the block
    release = grasp + int(np.argmax(kf.target_gripper_open[grasp:]))  # the hand opens there again
    place_xy = kf.tcp_pose[release, :2]
    drawer = traj.env_id == "ReopenDrawer-v1"
    ajar = rng.uniform(0.003, 0.015)
    set_down_off = rng.uniform(-1, 1, 2) * 0.02 / np.sqrt(2)
    for j, (pose, gripper_open, ignore) in enumerate(actions):
        position = pose[:3].copy()
        if j <= cue:  # predicted from an observation before the cue
            if drawer and j == grasp + 1:  # the push stops short: ajar, not 12 mm past shut
                position[1] -= 0.012 + ajar
            elif not drawer and grasp < j <= release + 1 and np.linalg.norm(position[:2] - place_xy) < 0.03:
                position[:2] += set_down_off  # carrying to, setting down at and lifting off the spot
            elif not ignore:
                offset = rng.normal(size=3)
                position += offset / np.linalg.norm(offset) * rng.uniform(0.0, 0.01)
        executor.act(position, pose[3:], bool(gripper_open), bool(ignore))
        states.append(map_nested(env.unwrapped.get_state_dict(), lambda x: x.cpu().numpy()))
    return states


@pytest.fixture(scope="module")
def executor_replays(cue_demos):
    """Every demo of ``cue_demos`` replayed by ``_keyframe_replay`` -> (env_id, {seed: [(states, cue, decision
    observation) per variation]})."""
    env_id, demos = cue_demos
    env = gym.make(env_id, obs_mode="none", render_backend="none", control_mode="pd_joint_pos")
    replays = {}
    for seed, runs in demos.items():
        replays[seed] = []
        for variation, (traj, kf) in enumerate(runs):
            states = _keyframe_replay(env, traj, kf, np.random.default_rng([seed, variation]))
            undecided = _undecided_keyframes(traj, kf)
            replays[seed].append((states, int(undecided[0]) + 1, int(undecided[-1]) + 1))
    env.close()
    return env_id, replays


@pytest.mark.render
def test_the_executor_leaves_no_trace_of_the_variation_after_the_cue(executor_replays):
    """What a memoryless policy sees after the cue must not depend on how it got there. The demos' keyframe poses,
    replayed through the closed-loop executor with a policy's errors before the cue (which differ between
    variations), leave at the cue and at the observation the first memory decision is predicted from: the arm's
    joints within 2e-3 rad (canonical configurations: before, 0.08-0.1 rad), the scene within 0.5 mm (soft-close
    drawers and locating fixtures: before, a drawer 3-15 mm ajar, a block 2 cm off), and renders of the static
    cameras as alike as the demonstrators' (``test_variations_look_identical_after_the_cue_and_differ_before``)."""
    env_id, replays = executor_replays
    render_env = gym.make(env_id, obs_mode="rgb+depth", render_backend="cpu", control_mode="pd_joint_pos")
    u = render_env.unwrapped
    for seed, runs in replays.items():
        render_env.reset(seed=seed, options={"reconfigure": True, "variation": 0})
        assert all(cue == runs[0][1] and decision == runs[0][2] for _, cue, decision in runs), (seed, runs)
        for when in ("cue", "decision"):
            at = [states[cue if when == "cue" else decision] for states, cue, decision in runs]
            qpos = np.stack([s["articulations"]["panda"][0, 13:22] for s in at])
            spread = np.ptp(qpos, axis=0)
            assert spread[:7].max() < 2e-3 and spread[7:].max() < 1e-4, (env_id, seed, when, spread)
            scene = _signature_spread(env_id, u, at)
            assert scene < 0.0005, f"{env_id} seed {seed} at the {when}: scenes differ by {scene * 1000:.2f} mm"
        images_start = [_render_static_cameras(render_env, states[0]) for states, _, _ in runs]
        images_after = [_render_static_cameras(render_env, states[decision]) for states, _, decision in runs]
        changed_start = max(_changed_pixels(a, images_start[0]) for a in images_start[1:])
        changed_after = max(_changed_pixels(a, images_after[0]) for a in images_after[1:])
        assert changed_after < 0.2 * changed_start, (env_id, seed, changed_start, changed_after)
    render_env.close()
