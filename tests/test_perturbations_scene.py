"""Colosseum perturbations in the simulator (state only, no renderer): each physical and geometry factor changes
what it claims and nothing else, the unperturbed part of the scene is the same under every factor, and draws
are reproduced by the episode seed."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import sapien
import torch

import tasks.envs  # noqa: F401  (registers the task pack)
from tasks.planner import REST_QPOS
from tasks.perturbations import FACTORS, load_task_config
from tasks.perturbations.scene import dynamic_bodies

SEED = 5


def make_state_env(env_id: str, **kwargs):
    return gym.make(env_id, obs_mode="none", render_backend="none", control_mode="pd_joint_pos", **kwargs)


@pytest.fixture(scope="module", params=tasks.MEMORYBENCH_TASKS)
def task_env(request):
    env = make_state_env(request.param)
    yield request.param, env, load_task_config(request.param)
    env.close()


def reset_under(env, setting, seed: int = SEED):
    env.unwrapped.set_perturbation(setting)
    env.reset(seed=seed)
    return env.unwrapped


def scene_objects(u) -> dict:
    return {**u.scene.actors, **u.scene.articulations}


def _shape_half_extents(shape) -> np.ndarray:
    if isinstance(shape, sapien.physx.PhysxCollisionShapeBox):
        return np.asarray(shape.half_size)
    if isinstance(shape, sapien.physx.PhysxCollisionShapeSphere):
        return np.full(3, shape.radius)
    if isinstance(shape, sapien.physx.PhysxCollisionShapeCapsule):
        return np.array([shape.half_length + shape.radius, shape.radius, shape.radius])
    if isinstance(shape, sapien.physx.PhysxCollisionShapeCylinder):
        return np.array([shape.half_length, shape.radius, shape.radius])
    raise TypeError(type(shape).__name__)


def collision_aabb_size(obj) -> np.ndarray | None:
    """(3,) world AABB size of an object's collision shapes (convex meshes skipped), None if it has none."""
    corners = []
    links = obj.get_links() if hasattr(obj, "get_links") else [obj]
    for link in links:
        for body in link._bodies:
            for shape in body.collision_shapes:
                if isinstance(shape, (sapien.physx.PhysxCollisionShapeConvexMesh,
                                      sapien.physx.PhysxCollisionShapePlane)):
                    continue
                pose = body.entity_pose * shape.local_pose
                half = _shape_half_extents(shape)
                signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
                corners.append((pose.to_transformation_matrix()[:3, :3] @ (signs * half).T).T + pose.p)
    if not corners:
        return None
    corners = np.concatenate(corners)
    return corners.max(axis=0) - corners.min(axis=0)


def unperturbed_signature(env_id: str, u) -> dict[str, np.ndarray]:
    """What a factor must not change: variation, button and robot, task objects' positions on the table."""
    out = dict(variation=u.variation.numpy().copy(), button=u.button.pose.raw_pose.numpy().copy(),
               robot=u.agent.robot.get_qpos().numpy().copy())
    if env_id == "ReopenDrawer-v1":
        out["drawers"] = u.drawer_qpos().numpy().copy()
    elif env_id == "PutBlockBack-v1":
        out["block_xy"] = u.block.pose.p[:, :2].numpy().copy()
    else:
        out["blocks_xy"] = np.concatenate([u.patch_block.pose.p[:, :2].numpy(), u.center_block.pose.p[:, :2].numpy()])
    return out


def _bodies(u) -> dict[str, object]:
    out = {}
    for name, obj in scene_objects(u).items():
        for link in obj.get_links() if hasattr(obj, "get_links") else [obj]:
            for i, body in enumerate(link._bodies):
                out[f"{name}/{link.name}/{i}"] = body
    return out


def _physics(u) -> dict[str, tuple]:
    """body -> (mass, inertia, [(static, dynamic friction) per collision shape]) of every simulated body."""
    return {key: (body.mass, np.asarray(body.inertia).copy(),
                  [(s.physical_material.static_friction, s.physical_material.dynamic_friction)
                   for s in body.collision_shapes])
            for key, body in _bodies(u).items() if hasattr(body, "mass")}


@pytest.fixture(scope="module")
def baseline(task_env):
    """The unperturbed scene of SEED: signature, collision sizes and physics of every object."""
    env_id, env, config = task_env
    u = reset_under(env, "none")
    mo_bodies = {id(b) for n in config.manipulated.objects for b in dynamic_bodies(scene_objects(u)[n])}
    return dict(signature=unperturbed_signature(env_id, u),
                sizes={n: collision_aabb_size(o) for n, o in scene_objects(u).items()},
                physics=_physics(u), mo_bodies={k for k, b in _bodies(u).items() if id(b) in mo_bodies})


def _check_unperturbed(env_id, u, baseline, setting, atol=1e-6):
    got = unperturbed_signature(env_id, u)
    for key, value in baseline["signature"].items():
        np.testing.assert_allclose(got[key], value, atol=atol, err_msg=f"{setting} changed {key}")


def _check_reproduced(env, setting):
    u = env.unwrapped
    first_state, first_draw = u.get_state_dict(), u.perturbation_draw
    env.reset(seed=SEED + 1)
    assert u.perturbation_draw != first_draw, f"{setting}: seeds should draw differently"
    env.reset(seed=SEED)
    assert u.perturbation_draw == first_draw
    again = u.get_state_dict()
    for key in ("actors", "articulations"):
        assert again[key].keys() == first_state[key].keys()
        for name, value in first_state[key].items():
            torch.testing.assert_close(again[key][name], value, msg=f"{setting}: {name} not reproduced")


def test_all_keeps_the_unperturbed_scene_and_reset_seed_rebuilds_it(task_env, baseline):
    env_id, env, _ = task_env
    _check_unperturbed(env_id, reset_under(env, "all"), baseline, "all")
    _check_reproduced(env, "all")


@pytest.mark.slow
def test_every_setting_keeps_the_unperturbed_scene_and_reset_seed_rebuilds_it(task_env, baseline):
    env_id, env, _ = task_env
    for setting in FACTORS:
        _check_unperturbed(env_id, reset_under(env, setting), baseline, setting)
        _check_reproduced(env, setting)


def test_size_factors_scale_only_their_objects(task_env, baseline):
    env_id, env, config = task_env
    u = reset_under(env, ["mo_size", "ro_size"])
    scales = u.perturbation_draw.scales
    groups = {name: group for group in (config.manipulated, config.receiving) for name in group.objects}
    assert set(scales) == set(groups)
    for name, obj in scene_objects(u).items():
        size, before = collision_aabb_size(obj), baseline["sizes"][name]
        if before is None:
            continue
        if name in groups:
            # Everything stands on the table, so the height scales exactly.
            assert size[2] == pytest.approx(before[2] * scales[name], rel=1e-4), name
            assert abs(scales[name] - 1.0) > 1e-3
        else:
            np.testing.assert_allclose(size, before, atol=1e-6, err_msg=f"a size factor resized {name}")


def test_mass_and_friction_change_only_the_manipulated_objects(task_env, baseline):
    env_id, env, config = task_env
    u = reset_under(env, ["object_mass", "object_friction"])
    draw = u.perturbation_draw
    assert 0.75 <= draw.friction <= 1.0
    now = _physics(u)
    assert now.keys() == baseline["physics"].keys()
    for key, (mass, inertia, friction) in now.items():
        mass0, inertia0, friction0 = baseline["physics"][key]
        if key in baseline["mo_bodies"]:
            drawn = draw.masses[key.split("/")[0]]
            assert mass == pytest.approx(drawn, rel=1e-5)
            np.testing.assert_allclose(inertia, inertia0 * drawn / mass0, rtol=1e-4)
            assert friction and all(v == pytest.approx(draw.friction) for pair in friction for v in pair)
        else:
            assert mass == pytest.approx(mass0, rel=1e-6) and friction == friction0, f"{key} changed"
    _check_unperturbed(env_id, u, baseline, "object_mass+object_friction")


def test_distractors_rest_apart_in_their_areas_and_leave_the_task_alone(task_env):
    env_id, env, config = task_env

    def settle(setting):
        u = reset_under(env, setting)
        for _ in range(25):
            env.step(np.r_[REST_QPOS, 1.0])
        return u

    settled = unperturbed_signature(env_id, settle("none"))
    u = settle("distractor")
    specs = u.perturbation_draw.distractors
    assert len(specs) == config.distractor.per_area * len(config.distractor.areas)
    for i, spec in enumerate(specs):
        p = u.scene.actors[f"distractor_{i}"].pose.p[0].numpy()
        assert np.linalg.norm(p[:2] - np.asarray(spec.xy)) < 3e-3, f"distractor {i} ({spec.shape}) moved"
        assert p[2] == pytest.approx(spec.rest_height, abs=3e-3)
    for key, value in settled.items():
        np.testing.assert_allclose(unperturbed_signature(env_id, u)[key], value, atol=1e-5,
                                   err_msg=f"distractors disturbed {key}")


def test_unseeded_resets_draw_anew_and_a_seed_brings_a_draw_back():
    env = make_state_env("PutBlockBack-v1", perturbation="light_color")
    env.reset(seed=11)
    seeded = env.unwrapped.perturbation_draw
    draws = [seeded]
    for _ in range(2):
        env.reset()
        draws.append(env.unwrapped.perturbation_draw)
    assert len({d.light_color for d in draws}) == 3
    env.reset(seed=11)
    assert env.unwrapped.perturbation_draw == seeded
    env.close()


def test_geometry_factors_need_reconfiguration_every_episode():
    with pytest.raises(ValueError, match="reconfiguration_freq=1"):
        make_state_env("PutBlockBack-v1", perturbation="mo_size", reconfiguration_freq=0)
    env = make_state_env("PutBlockBack-v1", perturbation=["distractor", "light_color"])
    assert env.unwrapped.reconfiguration_freq == 1 and env.unwrapped.perturbation == ("light_color", "distractor")
    env.unwrapped.set_perturbation("light_color")
    assert env.unwrapped.reconfiguration_freq == 0
    env.close()
