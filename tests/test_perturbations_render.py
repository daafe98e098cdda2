"""Colosseum perturbations seen through the cameras (PutBlockBack-v1, CPU rendering): ``none`` is bit-identical
to no argument, each visual factor changes only the pixels of what it claims (by the baseline's segmentation)
and never the state or the geometry, ``camera_pose`` moves only the front and shoulder cameras, and a seed
brings back the same images."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import sapien
import torch
from transforms3d.euler import euler2quat

import tasks.envs  # noqa: F401  (registers the task pack)
from tasks.perturbations import load_task_config
from tasks.perturbations.scene import scene_object

pytestmark = pytest.mark.render

ENV_ID = "PutBlockBack-v1"
SEED = 2
CAMERAS = ("front", "left_shoulder", "right_shoulder", "overhead", "wrist")


def make_render_env(**kwargs):
    return gym.make(ENV_ID, obs_mode="rgb+depth+segmentation", render_backend="cpu", **kwargs)


@pytest.fixture(scope="module")
def env():
    env = make_render_env()
    yield env
    env.close()


def observe(env, setting, seed: int = SEED) -> dict:
    env.unwrapped.set_perturbation(setting)
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    return dict(
        rgb=np.stack([obs["sensor_data"][c]["rgb"][0].numpy() for c in CAMERAS]).astype(np.int16),
        depth=np.stack([obs["sensor_data"][c]["depth"][0].numpy() for c in CAMERAS]),
        seg=np.stack([obs["sensor_data"][c]["segmentation"][0, ..., 0].numpy() for c in CAMERAS]),
        extrinsic={c: obs["sensor_param"][c]["extrinsic_cv"][0].numpy() for c in CAMERAS},
        intrinsic={c: obs["sensor_param"][c]["intrinsic_cv"][0].numpy() for c in CAMERAS},
        state=u.get_state_dict(),
    )


@pytest.fixture(scope="module")
def baseline(env):
    return observe(env, "none")


def assert_same_state(a: dict, b: dict, what: str) -> None:
    for key in ("actors", "articulations"):
        assert a[key].keys() == b[key].keys(), what
        for name, value in a[key].items():
            torch.testing.assert_close(b[key][name], value, msg=f"{what} changed the state of {name}")


def segment_ids(u, names) -> set[int]:
    """Segmentation ids of the named scene objects (every link of an articulation)."""
    wanted = set()
    for name in names:
        obj = scene_object(u, name)
        wanted |= {id(o) for o in (obj.get_links() if hasattr(obj, "get_links") else [obj])}
    return {i for i, o in u.segmentation_id_map.items() if id(o) in wanted}


def test_none_is_bit_identical_to_no_argument(env, baseline):
    other = make_render_env(perturbation="none")
    for seed in (SEED, SEED + 1):
        plain = observe(env, None, seed)
        none = observe(other, "none", seed)
        for key in ("rgb", "depth", "seg"):
            assert np.array_equal(plain[key], none[key]), key
        assert_same_state(plain["state"], none["state"], "perturbation='none'")
    other.close()
    # Switching back from a factor restores the baseline exactly.
    observe(env, "light_color")
    again = observe(env, "none")
    assert np.array_equal(again["rgb"], baseline["rgb"])


def _claimed_ids(u, factor: str) -> set[int] | None:
    """Segmentation ids whose pixels ``factor`` may change (None: every pixel)."""
    config = load_task_config(ENV_ID)
    if factor.startswith("mo_"):
        return segment_ids(u, config.manipulated.objects)
    if factor.startswith("ro_"):
        return segment_ids(u, config.receiving.objects)
    if factor.startswith("table_"):
        return segment_ids(u, ["table-workspace"])
    if factor == "background_texture":
        return segment_ids(u, ["ground"]) | {0}  # the floor, and where nothing was (now the walls)
    return None


@pytest.mark.parametrize("factor", ["mo_color", "ro_color", "mo_texture", "ro_texture", "table_color",
                                    "table_texture", "background_texture", "light_color"])
def test_visual_factor_changes_only_its_pixels_never_state_or_geometry(env, baseline, factor):
    got = observe(env, factor)
    assert_same_state(baseline["state"], got["state"], factor)
    claimed_ids = _claimed_ids(env.unwrapped, factor)
    if claimed_ids is None:
        claimed = np.ones_like(baseline["seg"], bool)
    else:
        claimed = np.isin(baseline["seg"], list(claimed_ids))
    changed = np.abs(got["rgb"] - baseline["rgb"]).max(axis=-1) > 0
    assert changed.sum() > 20, f"{factor} changed no pixels"
    assert not (changed & ~claimed).any(), f"{factor} changed {int((changed & ~claimed).sum())} pixels it does not own"
    if claimed_ids is None:
        assert changed.mean() > 0.5, "the light colour should change most of the image"
    unchanged_geometry = ~claimed if factor == "background_texture" else np.ones_like(claimed)
    assert np.array_equal(got["depth"][unchanged_geometry], baseline["depth"][unchanged_geometry])
    assert np.array_equal(got["seg"][unchanged_geometry], baseline["seg"][unchanged_geometry])


def test_camera_pose_moves_only_front_and_shoulder_cameras(env, baseline):
    got = observe(env, "camera_pose")
    offsets = env.unwrapped.perturbation_draw.camera_offsets
    assert_same_state(baseline["state"], got["state"], "camera_pose")
    for cam in CAMERAS:
        np.testing.assert_array_equal(got["intrinsic"][cam], baseline["intrinsic"][cam])
        if cam not in offsets:
            np.testing.assert_array_equal(got["extrinsic"][cam], baseline["extrinsic"][cam], err_msg=cam)
            continue
        (r0, t0), (r1, t1) = [(e[:, :3], e[:, 3]) for e in (baseline["extrinsic"][cam], got["extrinsic"][cam])]
        moved = -r1.T @ t1 - (-r0.T @ t0)  # camera centres in the world
        np.testing.assert_allclose(moved, offsets[cam].position, atol=1e-4)
        delta = sapien.Pose(q=euler2quat(*offsets[cam].euler, "sxyz")).to_transformation_matrix()[:3, :3]
        assert _angle(r1 @ r0.T) == pytest.approx(_angle(delta), abs=1e-4)
        assert 0 < _angle(delta) <= 0.05 * np.sqrt(3) + 1e-6


def _angle(rotation: np.ndarray) -> float:
    """Rotation angle (radians) of a 3x3 rotation matrix."""
    return float(np.arccos(np.clip((np.trace(rotation) - 1) / 2, -1, 1)))


def test_ro_size_scales_the_patches_footprints(env, baseline):
    def footprints(u):
        return {name: np.diff(scene_object(u, name)._objs[0].find_component_by_type(
            sapien.render.RenderBodyComponent).compute_global_aabb_tight(), axis=0)[0]
            for name in load_task_config(ENV_ID).receiving.objects}

    observe(env, "none")
    before = footprints(env.unwrapped)
    observe(env, "ro_size")
    scales = env.unwrapped.perturbation_draw.scales
    for name, size in footprints(env.unwrapped).items():
        np.testing.assert_allclose(size, before[name] * scales[name], rtol=1e-4, err_msg=name)


def test_a_seed_brings_back_the_same_images_under_all(env):
    first = observe(env, "all", SEED)
    other = observe(env, "all", SEED + 1)
    again = observe(env, "all", SEED)
    assert np.array_equal(first["rgb"], again["rgb"]) and np.array_equal(first["depth"], again["depth"])
    assert not np.array_equal(first["rgb"], other["rgb"])
