"""The Colosseum task suite (state only, no renderer): every task registers, resets deterministically per seed,
is not solved by a robot that holds still, names its variation in the instruction, is solved by its demonstrator,
and judges success by the task's condition (not by where the robot is); its Colosseum factors follow the paper's
table, ``none`` changes nothing and a seed brings back the same perturbed scene."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

import tasks.envs  # noqa: F401  (registers the task pack)
from mani_skill.utils.structs.pose import Pose
from tasks import COLOSSEUM_TASKS
from tasks.perturbations import FACTORS, FactorNotApplicable, applicable_factors
from tasks.perturbations.scene import dynamic_bodies, scene_object
from tasks.perturbations.config import load_task_config
from tasks.planner import REST_QPOS
from tasks.solvers.registry import get_demonstrator

# The Colosseum's 20 tasks in the order of the SAM2Act paper's appendix table (RLBench names).
PAPER_ORDER = (
    "basketball_in_hoop", "close_box", "close_laptop_lid", "empty_dishwasher", "get_ice_from_fridge", "hockey",
    "meat_on_grill", "move_hanger", "wipe_desk", "open_drawer", "slide_block_to_color_target", "reach_and_drag",
    "put_money_in_safe", "place_wine_at_rack_location", "insert_onto_square_peg", "stack_cups", "turn_oven_on",
    "straighten_rope", "setup_chess", "scoop_with_spatula",
)
# Factors the paper's table marks "-" for a task; they must raise.
NOT_IN_PAPER = {
    "BasketballInHoop-v1": ("ro_texture",), "CloseBox-v1": ("ro_color", "mo_texture", "ro_texture", "ro_size"),
    "CloseLaptopLid-v1": ("ro_color", "mo_texture", "ro_texture", "ro_size"),
    "Hockey-v1": ("mo_texture",), "MeatOnGrill-v1": ("mo_texture", "ro_texture", "ro_size"),
    "OpenDrawer-v1": ("ro_color", "mo_texture", "ro_texture", "ro_size"),
    "SlideBlockToColorTarget-v1": ("ro_color", "ro_texture", "mo_size", "ro_size"),
    "ReachAndDrag-v1": (), "PlaceWineAtRackLocation-v1": ("mo_texture",), "InsertOntoSquarePeg-v1": ("mo_texture",),
    "StackCups-v1": ("ro_color", "ro_texture", "ro_size"),
    "TurnOvenOn-v1": ("ro_color", "mo_texture", "ro_texture", "ro_size"),
    "GetIceFromFridge-v1": ("ro_texture",),
    "EmptyDishwasher-v1": ("mo_texture",),
    "SetupChess-v1": ("ro_texture", "ro_size"),
    "PutMoneyInSafe-v1": ("ro_size",),
    "ScoopWithSpatula-v1": (),
    "MoveHanger-v1": ("mo_texture", "ro_texture", "mo_size", "ro_size"),
    "WipeDesk-v1": ("ro_color", "ro_texture", "ro_size"),
    "StraightenRope-v1": ("ro_color", "ro_texture", "mo_size", "ro_size"),
}
DEMO_SEED = 3  # among the seeds the demonstrators were tuned on (0..99); measurement uses 600000..600099


def make_state_env(env_id: str, **kwargs):
    return gym.make(env_id, obs_mode="none", render_backend="none", control_mode="pd_joint_pos", **kwargs)


def flat_state(u) -> np.ndarray:
    out = []

    def walk(d):
        for k in sorted(d):
            v = d[k]
            if isinstance(v, dict):
                walk(v)
            else:
                out.append(np.asarray(v.cpu() if torch.is_tensor(v) else v, dtype=np.float64).ravel())

    walk(u.get_state_dict())
    return np.concatenate(out)


def hold_still(env, steps: int) -> None:
    for _ in range(steps):
        env.step(np.r_[REST_QPOS, 1.0])


@pytest.fixture(scope="module", params=COLOSSEUM_TASKS)
def task_env(request):
    env = make_state_env(request.param)
    yield request.param, env
    env.close()


def rlbench_name(env_id: str) -> str:
    from tasks.perturbations.config import config_name
    return config_name(env_id)


def test_suite_is_in_the_papers_order_and_registered_with_demonstrators():
    names = [rlbench_name(t) for t in COLOSSEUM_TASKS]
    assert len(COLOSSEUM_TASKS) >= 9 and len(set(COLOSSEUM_TASKS)) == len(COLOSSEUM_TASKS)
    assert all(n in PAPER_ORDER for n in names), names
    assert [PAPER_ORDER.index(n) for n in names] == sorted(PAPER_ORDER.index(n) for n in names)
    for env_id in COLOSSEUM_TASKS:
        assert callable(get_demonstrator(env_id))


def test_reset_is_deterministic_per_seed_and_seeds_differ(task_env):
    env_id, env = task_env
    env.reset(seed=11)
    first = flat_state(env.unwrapped)
    env.reset(seed=12)
    other = flat_state(env.unwrapped)
    env.reset(seed=11)
    again = flat_state(env.unwrapped)
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, other), f"{env_id}: seeds 11 and 12 gave the same scene"


def test_not_solved_at_reset_nor_by_holding_still(task_env):
    env_id, env = task_env
    for variation in range(env.unwrapped.num_variations):
        env.reset(seed=21, options={"variation": variation})
        assert not bool(env.unwrapped.evaluate()["success"][0]), f"{env_id} v{variation}: solved at reset"
        hold_still(env, 50)
        assert not bool(env.unwrapped.evaluate()["success"][0]), f"{env_id} v{variation}: solved by holding still"


def test_instruction_names_the_variation_and_bad_variations_are_rejected(task_env):
    env_id, env = task_env
    u = env.unwrapped
    seen = set()
    for variation in range(u.num_variations):
        env.reset(seed=2, options={"variation": variation})
        assert int(u.variation[0]) == variation
        seen.add(u.instruction)
        if u.num_variations > 1:
            assert u.VARIATION_NAMES[variation] in u.instruction.split()
    assert len(seen) == u.num_variations
    with pytest.raises(ValueError, match=f"allowed integers 0..{u.num_variations - 1}"):
        env.reset(seed=2, options={"variation": u.num_variations})


def test_demonstrator_solves_a_seed(task_env):
    env_id, env = task_env
    assert get_demonstrator(env_id)(env, DEMO_SEED, None), f"{env_id}: demonstrator failed on seed {DEMO_SEED}"
    assert bool(env.unwrapped.evaluate()["success"][0])


def _teleport(actor, xyz) -> None:
    actor.set_pose(Pose.create_from_pq(torch.as_tensor(np.asarray(xyz, dtype=np.float32))[None]))
    actor.set_linear_velocity(torch.zeros(1, 3))
    actor.set_angular_velocity(torch.zeros(1, 3))


def test_slide_block_counts_only_the_named_target():
    env = make_state_env("SlideBlockToColorTarget-v1")
    u = env.unwrapped
    env.reset(seed=4, options={"variation": 1})
    half = float(u.block.pose.p[0, 2])
    named = u.target_center()[0].numpy()
    others = [t.pose.p[0].numpy() for k, t in enumerate(u.targets) if k != 1]
    _teleport(u.block, [others[0][0], others[0][1], half])
    assert not bool(u.evaluate()["success"][0])
    _teleport(u.block, [named[0] + 0.03, named[1] - 0.03, half])
    assert bool(u.evaluate()["success"][0])
    env.close()


def test_meat_on_grill_wants_the_named_meat_and_drawer_the_named_drawer():
    env = make_state_env("MeatOnGrill-v1")
    u = env.unwrapped
    env.reset(seed=4, options={"variation": 0})  # chicken
    top = u.grate_center()[0].numpy()
    _teleport(u.steak, top + [0.0, 0.0, 0.012])
    assert not bool(u.evaluate()["success"][0])
    _teleport(u.chicken, top + [0.0, 0.0, 0.025])
    _teleport(u.steak, top + [0.0, 0.0, 0.3])  # off the grill (in the air)
    assert bool(u.evaluate()["success"][0])
    env.close()
    env = make_state_env("OpenDrawer-v1")
    u = env.unwrapped
    env.reset(seed=4, options={"variation": 2})
    u.cabinet.set_qpos(torch.tensor([[0.2, 0.2, 0.0]]))
    assert not bool(u.evaluate()["success"][0])
    u.cabinet.set_qpos(torch.tensor([[0.0, 0.0, 0.2]]))
    assert bool(u.evaluate()["success"][0])
    env.close()


# ---------------------------------------------------------------------- Colosseum factors
@pytest.mark.parametrize("env_id", COLOSSEUM_TASKS)
def test_factors_follow_the_papers_table_and_the_rest_raise(env_id):
    applicable = set(applicable_factors(env_id))
    assert applicable and applicable <= set(FACTORS)
    for factor in NOT_IN_PAPER[env_id]:
        assert factor not in applicable
        with pytest.raises(FactorNotApplicable, match=factor):
            make_state_env(env_id, perturbation=factor)
    config = load_task_config(env_id)
    rigid = config.manipulated.objects and config.object_mass is not None
    assert ({"object_mass", "object_friction"} <= applicable) == bool(rigid)


# make test runs the next test on the 8 tasks quickest to build (articulated and rigid ones, with mass ranges and
# distractors: every kind of factor); make test-slow runs it on the other 12 as well (2-3x as long each).
QUICK_TO_BUILD = {"BasketballInHoop-v1", "CloseBox-v1", "EmptyDishwasher-v1", "GetIceFromFridge-v1", "OpenDrawer-v1",
                  "ReachAndDrag-v1", "ScoopWithSpatula-v1", "TurnOvenOn-v1"}


@pytest.mark.parametrize("env_id", [t if t in QUICK_TO_BUILD else pytest.param(t, marks=pytest.mark.slow)
                                    for t in COLOSSEUM_TASKS])
def test_none_is_bit_identical_and_a_seed_brings_back_the_perturbed_scene(env_id):
    plain, none = make_state_env(env_id), make_state_env(env_id, perturbation="none")
    for env in (plain, none):
        env.reset(seed=7)
        hold_still(env, 10)
    np.testing.assert_array_equal(flat_state(plain.unwrapped), flat_state(none.unwrapped))
    base = flat_state(plain.unwrapped)
    plain.close()
    none.close()

    env = make_state_env(env_id, perturbation="all")
    u = env.unwrapped

    def scene():
        env.reset(seed=7)
        masses = [b.mass for name in u._perturbation.config.manipulated.objects
                  for b in dynamic_bodies(scene_object(u, name))] if "object_mass" in u.perturbation else []
        hold_still(env, 10)
        return flat_state(u), masses, u.perturbation_draw

    first, masses, draw = scene()
    env.reset(seed=8)
    again, masses_again, draw_again = scene()
    np.testing.assert_array_equal(first, again)
    assert masses == masses_again and draw.scales == draw_again.scales
    assert first.shape != base.shape or not np.array_equal(first, base), f"{env_id}: 'all' changed nothing"
    env.close()
