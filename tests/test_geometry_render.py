"""The observation pipeline on a real SAPIEN observation of ReopenDrawer-v1 (needs rendering)."""
from __future__ import annotations

import itertools

import gymnasium as gym
import pytest
import torch

import tasks.envs  # noqa: F401  (registers the task pack)
from sam2act_ms.geometry import (
    VIEWS,
    CubeNormalizer,
    OrthoRenderer,
    crop_to_bounds,
    fuse_cameras,
    project_to_views,
    zoom_in,
    zoom_out,
)

CAMERAS = ("front", "left_shoulder", "right_shoulder", "overhead", "wrist")
# The handle bar's half size in the world frame (the cabinet is yawed so the bar runs along x), plus a margin for
# the 1 mm depth quantisation and a pixel of splat.
HANDLE_HALF = torch.tensor([0.055, 0.009, 0.009]) + 0.006


@pytest.fixture(scope="module")
def drawer_state():
    """One ReopenDrawer-v1 state: the rgb+depth observation, the open drawer's handle centre (1, 3) and, per camera,
    the simulator's own world position of every pixel (1, H*W, 3) from the camera's position texture."""
    env = gym.make("ReopenDrawer-v1", obs_mode="rgb+depth", render_backend="cpu")
    try:
        obs, _ = env.reset(seed=0, options={"variation": 0})  # the bottom drawer open
        task = env.unwrapped
        handle = task.handle_position(int(task.variation[0]))
        true_points = []
        for cam in CAMERAS:
            position_mm = task.scene.sensors[cam].get_obs(rgb=False, depth=False, position=True,
                                                          segmentation=False)["position"]  # OpenGL camera frame
            cam2world = obs["sensor_param"][cam]["cam2world_gl"]
            world = torch.einsum("bij,bhwj->bhwi", cam2world[:, :3, :3], position_mm.float() / 1000)
            true_points.append((world + cam2world[:, None, None, :3, 3]).flatten(1, 2))
    finally:
        env.close()
    return obs, handle, torch.cat(true_points, 1)


@pytest.mark.render
def test_fused_cloud_matches_the_simulator_positions(drawer_state):
    obs, _, true_points = drawer_state
    points, _, valid = fuse_cameras(obs, CAMERAS)
    error = (points - true_points).norm(dim=-1)[valid]
    # both sides are quantised to whole millimetres; a half-pixel slip in the intrinsics would be 5 mm
    assert error.median() < 1e-3 and error.max() < 2.5e-3


@pytest.mark.render
def test_drawer_handle_lands_in_the_expected_pixels(drawer_state):
    obs, handle, _ = drawer_state
    points, rgb, valid = fuse_cameras(obs, CAMERAS)
    valid = crop_to_bounds(points, valid)
    near_handle = ((points[0] - handle[0]).abs() <= HANDLE_HALF).all(-1) & valid[0]
    assert near_handle.sum() >= 100  # the cameras see the bar, and fusion puts it where the simulator has it
    # the bar's surface is 9 mm from its centre line
    assert (points[0, valid[0]] - handle[0]).norm(dim=-1).min() < 0.011

    cube = CubeNormalizer()
    cube_points, centre = cube.to_cube(points), cube.to_cube(handle)
    corners = handle + torch.tensor(list(itertools.product([-1.0, 1.0], repeat=3))) * HANDLE_HALF  # (8, 3)
    for name, size, zoomed, min_pixels in (("coarse", 112, False, 5), ("fine", 64, True, 20)):
        scene, box = cube_points, cube.to_cube(corners)[None]
        if zoomed:
            scene, box = zoom_in(cube_points, centre), zoom_in(box, centre)
        images = OrthoRenderer(size, splat_radius=1).render(scene, rgb, valid)[0]  # (V, 10, H, W)
        footprint = project_to_views(box, size)[0]  # (8, V, 2) the box corners' pixels
        views_showing_handle = 0
        for v, view in enumerate(VIEWS):
            xyz = images[v, 0:3].permute(1, 2, 0).reshape(1, -1, 3)
            world = cube.to_world(zoom_out(xyz, centre) if zoomed else xyz).view(size, size, 3)
            shows_handle = ((world - handle[0]).abs() <= HANDLE_HALF).all(-1) & (images[v, 6] >= 0)
            rows, cols = shows_handle.nonzero(as_tuple=True)
            lo, hi = footprint[:, v].amin(0).floor() - 1, footprint[:, v].amax(0).ceil() + 1
            assert ((cols >= lo[0]) & (cols <= hi[0]) & (rows >= lo[1]) & (rows <= hi[1])).all(), (name, view)
            views_showing_handle += int(len(rows) >= min_pixels)
            if zoomed:  # the dark metal bar, not the beige drawer front behind it
                assert len(rows) >= min_pixels, (name, view)
                assert (images[v, 3:6].mean(0)[shows_handle] < 0.5).float().mean() > 0.6, view
        # At the coarse scale the cabinet's side panel (at +y) may hide the handle from the side view; the zoomed
        # views crop everything beyond 12.5 cm, so they all see it.
        assert views_showing_handle >= (3 if zoomed else 2), name
