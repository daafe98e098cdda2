"""Observation geometry: fusion, virtual views, heatmaps <-> 3D, zoom and augmentation (sam2act_ms.geometry)."""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from sam2act_ms.geometry import (
    BACKGROUND_DEPTH,
    DEFAULT_BOUNDS,
    NUM_RENDER_CHANNELS,
    VIEWS,
    CubeNormalizer,
    HeatmapTo3D,
    OrthoRenderer,
    SceneBounds,
    crop_to_bounds,
    fuse_cameras,
    gaussian_heatmaps,
    project_to_views,
    se3_augment,
    unproject_from_views,
    view_depths,
    zoom_in,
    zoom_out,
)
from benchmarks.reference_renderer import reference_render
from synthetic_scenes import TABLETOP_CAMERAS, TabletopScene, tabletop_observation

TOP, FRONT, SIDE = (VIEWS.index(v) for v in ("top", "front", "side"))


def _generator(seed: int = 0) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


# ---------------------------------------------------------------- fusion, bounds, normalisation


def test_fused_points_lie_on_the_raycast_scene():
    scene = TabletopScene()
    obs = tabletop_observation(batch=2, size=64, scene=scene)
    cameras = tuple(TABLETOP_CAMERAS)
    points, rgb, valid = fuse_cameras(obs, cameras)
    assert points.shape == (2, len(cameras) * 64 * 64, 3) and rgb.shape == points.shape
    assert torch.equal(valid, torch.cat([obs["sensor_data"][c]["depth"].flatten(1) > 0 for c in cameras], 1))
    colour = (rgb[valid] * 255).round().to(torch.uint8)
    on_sphere = (colour == torch.tensor(scene.sphere_rgb, dtype=torch.uint8)).all(-1)
    on_table = (colour == torch.tensor(scene.table_rgb, dtype=torch.uint8)).all(-1)
    assert on_sphere.sum() > 100 and on_table.sum() > 1000
    sphere_distance = (points[valid][on_sphere] - torch.tensor(scene.sphere_center)).norm(dim=-1)
    # depth is stored in whole millimetres, so a point is off the surface by at most ~0.5 mm along its ray
    assert (sphere_distance - scene.sphere_radius).abs().max() < 1.5e-3
    assert points[valid][on_table][:, 2].abs().max() < 1.5e-3


def test_fuse_cameras_names_the_missing_camera():
    obs = tabletop_observation(batch=1, size=8, cameras=("front",))
    with pytest.raises(KeyError, match="wrist"):
        fuse_cameras(obs, ["front", "wrist"])


def test_crop_and_cube_normalisation_are_consistent():
    bounds = SceneBounds(lo=(-0.5, -0.5, 0.0), hi=(0.5, 0.5, 1.0))
    points = torch.tensor([[[0.0, 0.0, 0.5], [0.5, 0.5, 1.0], [0.6, 0.0, 0.5], [0.0, 0.0, -0.01]]])
    valid = torch.tensor([[True, True, True, False]])
    assert crop_to_bounds(points, valid, bounds).tolist() == [[True, True, False, False]]
    cube = CubeNormalizer(bounds)
    corners = torch.tensor([bounds.lo, bounds.hi])
    assert torch.allclose(cube.to_cube(corners), torch.tensor([[-1.0] * 3, [1.0] * 3]))
    world = torch.rand(100, 3, generator=_generator()) * 2 - 0.5
    assert torch.allclose(cube.to_world(cube.to_cube(world)), world, atol=1e-6)
    with pytest.raises(ValueError, match="lo < hi"):
        SceneBounds(lo=(0.0, 0.0, 0.0), hi=(1.0, -1.0, 1.0))


def test_default_bounds_hold_the_tabletop_workspace():
    cube = CubeNormalizer(DEFAULT_BOUNDS)
    workspace = torch.tensor([[-0.25, -0.45, 0.0], [0.35, 0.45, 0.0], [0.3, 0.0, 0.9], [-0.4, 0.3, 0.5]])
    assert (cube.to_cube(workspace).abs() < 1).all()
    assert cube.metres_per_unit() == pytest.approx((0.5, 0.5, 0.5))


# ---------------------------------------------------------------- projection and unprojection


@pytest.mark.parametrize("img_size", [224, 64])
def test_project_then_unproject_within_half_a_pixel_at_the_coarse_scale(img_size):
    points = torch.rand(1, 500, 3, generator=_generator()) * 2 - 1
    uv = project_to_views(points, img_size)  # (1, P, V, 2)
    pixel_centre = uv.round()  # the pixel a point lands in, as the renderer stores it
    back = unproject_from_views(pixel_centre, view_depths(points), img_size)  # (1, P, V, 3)
    error_px = (back - points[:, :, None]).abs() * (img_size / 2)
    assert error_px.max() <= 0.5 + 1e-4
    assert torch.allclose(unproject_from_views(uv, view_depths(points), img_size), points[:, :, None].expand_as(back),
                          atol=1e-6)


def test_project_then_unproject_within_a_millimetre_at_the_fine_scale():
    img_size = 224
    cube = CubeNormalizer()
    centre_world = torch.tensor([[0.12, -0.08, 0.15]])
    world = centre_world[:, None] + (torch.rand(1, 500, 3, generator=_generator(1)) - 0.5) * 0.24  # +-12 cm
    centre = cube.to_cube(centre_world)
    fine = zoom_in(cube.to_cube(world), centre)
    assert fine.abs().max() <= 1.0
    pixel_centre = project_to_views(fine, img_size).round()
    back_fine = unproject_from_views(pixel_centre, view_depths(fine), img_size)  # (1, P, V, 3)
    back_world = cube.to_world(zoom_out(back_fine.flatten(1, 2), centre)).view_as(back_fine)
    assert (back_world - world[:, :, None]).norm(dim=-1).max() < 1e-3


def test_view_axes_follow_the_documented_table():
    # +x is up in the top view, +y is right in the front view, +x is left in the side view, +z is up otherwise
    size = 10
    origin = project_to_views(torch.zeros(1, 1, 3), size)[0, 0]
    for axis, view, image_axis, sign in [(0, TOP, 1, -1), (1, TOP, 0, -1), (1, FRONT, 0, +1), (2, FRONT, 1, -1),
                                         (0, SIDE, 0, -1), (2, SIDE, 1, -1)]:
        step = torch.zeros(1, 1, 3)
        step[..., axis] = 0.4
        moved = project_to_views(step, size)[0, 0]
        assert (moved[view, image_axis] - origin[view, image_axis]).item() == pytest.approx(sign * 0.4 * size / 2)
    near = view_depths(torch.tensor([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
    assert near.diagonal().tolist() == [0.0, 0.0, 0.0]


# ---------------------------------------------------------------- renderer


def _sphere(center, radius, count, generator):
    direction = torch.randn(count, 3, generator=generator)
    return torch.tensor(center) + radius * direction / direction.norm(dim=-1, keepdim=True)


def _cube_surface(center, half, count, generator):
    points = (torch.rand(count, 3, generator=generator) * 2 - 1) * half
    face_axis = torch.randint(0, 3, (count,), generator=generator)
    face_sign = torch.randint(0, 2, (count,), generator=generator) * 2 - 1
    points[torch.arange(count), face_axis] = face_sign * half
    return points + torch.tensor(center)


def test_synthetic_scene_renders_where_it_should_and_the_nearest_point_wins():
    size = 64
    gen = _generator(2)
    cube_c, sky_c, near_c = (0.0, 0.0, 0.0), (0.0, 0.0, 0.6), (0.6, 0.0, 0.0)
    parts = [_cube_surface(cube_c, 0.25, 20000, gen), _sphere(sky_c, 0.2, 20000, gen),
             _sphere(near_c, 0.2, 20000, gen)]
    colours = torch.tensor([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    points = torch.cat(parts)[None]
    rgb = torch.cat([c.expand(len(p), 3) for c, p in zip(colours, parts)])[None]
    images = OrthoRenderer(size).render(points, rgb)
    assert images.shape == (1, 3, NUM_RENDER_CHANNELS, size, size) and images.dtype == torch.float32

    centres = torch.tensor([cube_c, sky_c, near_c])
    expected_uv = project_to_views(centres[None], size)[0]  # (3 objects, V, 2)
    for view in range(3):
        for obj in range(3):
            mask = (images[0, view, 3:6] == colours[obj][:, None, None]).all(0)
            if not mask.any():
                continue  # fully hidden behind another object in this view
            rows, cols = mask.nonzero(as_tuple=True)
            # visible pixels stay inside the object's projected silhouette
            radius_px = (0.25 * math.sqrt(2) if obj == 0 else 0.2) * size / 2 + 1
            dist = torch.stack([cols - expected_uv[obj, view, 0], rows - expected_uv[obj, view, 1]]).float().norm(dim=0)
            assert dist.max() <= radius_px, (VIEWS[view], obj)
    centre_px = int(expected_uv[0, TOP, 1].round()), int(expected_uv[0, TOP, 0].round())
    # top view: the sphere above the cube hides it; front view: the sphere at +x hides it
    assert images[0, TOP, 3:6, centre_px[0], centre_px[1]].tolist() == colours[1].tolist()
    assert images[0, FRONT, 3:6, centre_px[0], centre_px[1]].tolist() == colours[2].tolist()
    assert images[0, SIDE, 3:6, centre_px[0], centre_px[1]].tolist() == colours[0].tolist()
    # depth of the top view's centre is the sphere's top, z = 0.8 -> (1 - 0.8) / 2
    assert images[0, TOP, 6, centre_px[0], centre_px[1]].item() == pytest.approx(0.1, abs=2 / size)
    # the sky sphere is above the cube in front and side views, the near sphere is up in the top view
    for view in (FRONT, SIDE):
        assert expected_uv[1, view, 1] < expected_uv[0, view, 1]
    assert expected_uv[2, TOP, 1] < expected_uv[0, TOP, 1]
    # every drawn pixel stores a point that projects into that pixel, with its own depth
    drawn = images[0, :, 6] != BACKGROUND_DEPTH
    xyz = images[0, :, 0:3].permute(0, 2, 3, 1)  # (V, H, W, 3)
    uv = project_to_views(xyz.reshape(1, -1, 3), size)[0].view(3, size, size, 3, 2)
    for view in range(3):
        rows, cols = drawn[view].nonzero(as_tuple=True)
        assert torch.equal(uv[view, rows, cols, view].round().long(), torch.stack([cols, rows], -1))
        assert torch.equal(images[0, view, 6, rows, cols], view_depths(xyz[view, rows, cols])[:, view])


def _naive_render(points, rgb, valid, size, splat_radius):
    """Point-by-point z-buffer written as plainly as possible (slow; for tiny scenes)."""
    batch, count, _ = points.shape
    images = torch.zeros(batch, 3, NUM_RENDER_CHANNELS, size, size)
    images[:, :, 6] = BACKGROUND_DEPTH
    best = torch.full((batch, 3, size, size), math.inf)
    uv = project_to_views(points, size)
    depth = view_depths(points)
    for b in range(batch):
        for n in range(count):
            if not valid[b, n] or points[b, n].abs().max() > 1:
                continue
            for v in range(3):
                col, row = (min(max(int(math.floor(c + 0.5)), 0), size - 1) for c in uv[b, n, v].tolist())
                for dr in range(-splat_radius, splat_radius + 1):
                    for dc in range(-splat_radius, splat_radius + 1):
                        r, c = row + dr, col + dc
                        if dr * dr + dc * dc > splat_radius ** 2 or not (0 <= r < size and 0 <= c < size):
                            continue
                        if depth[b, n, v] < best[b, v, r, c]:  # strict: earlier points win ties
                            best[b, v, r, c] = depth[b, n, v]
                            images[b, v, 0:3, r, c] = points[b, n]
                            images[b, v, 3:6, r, c] = rgb[b, n]
                            images[b, v, 6, r, c] = depth[b, n, v]
    centres = (torch.arange(size) + 0.5) * 2 / size - 1
    images[:, :, 7] = torch.tensor([-1.0, 0.0, 1.0])[:, None, None]
    images[:, :, 8] = centres[:, None]
    images[:, :, 9] = centres[None, :]
    return images


@pytest.mark.parametrize("splat_radius", [0, 1, 2])
def test_renderer_equals_a_naive_point_loop(splat_radius):
    gen = _generator(3)
    size, count = 12, 150
    points = torch.rand(2, count, 3, generator=gen) * 2.4 - 1.2  # some fall outside the cube
    points[:, 100:] = points[:, :50]  # exact duplicates: equal depths, so ties decide
    points[:, 140:, 2] = 1.0  # on the top face (depth exactly 0 in the top view)
    rgb = torch.rand(2, count, 3, generator=gen)
    valid = torch.rand(2, count, generator=gen) > 0.2
    expected = _naive_render(points, rgb, valid, size, splat_radius)
    ours = OrthoRenderer(size, splat_radius).render(points, rgb, valid)
    assert torch.equal(ours[:, :, :7], expected[:, :, :7])  # bit-exact z-buffer, ties to the earlier point
    assert torch.allclose(ours[:, :, 7:], expected[:, :, 7:])
    assert torch.equal(reference_render(points, rgb, valid, size, splat_radius), ours)


def test_renderer_on_fused_tabletop_equals_the_benchmark_reference():
    obs = tabletop_observation(batch=2, size=48)
    points, rgb, valid = fuse_cameras(obs, tuple(TABLETOP_CAMERAS))
    valid = crop_to_bounds(points, valid)
    cube_points = CubeNormalizer().to_cube(points)
    for size, radius in [(40, 0), (24, 1)]:
        ours = OrthoRenderer(size, radius).render(cube_points, rgb, valid)
        assert torch.equal(ours, reference_render(cube_points, rgb, valid, size, radius))
    # samples are independent: rendering one alone gives the same images
    alone = OrthoRenderer(40).render(cube_points[1:], rgb[1:], valid[1:])
    assert torch.equal(alone[0], OrthoRenderer(40).render(cube_points, rgb, valid)[1])


def test_empty_scene_is_all_background():
    size = 8
    images = OrthoRenderer(size, splat_radius=1).render(torch.zeros(2, 5, 3), torch.ones(2, 5, 3),
                                                        torch.zeros(2, 5, dtype=torch.bool))
    assert (images[:, :, 0:6] == 0).all() and (images[:, :, 6] == BACKGROUND_DEPTH).all()
    assert images[0, :, 7, 0, 0].tolist() == [-1.0, 0.0, 1.0]
    assert images[0, 0, 8, :, 0].tolist() == pytest.approx([(i + 0.5) / 4 - 1 for i in range(size)])
    assert images[0, 0, 9, 0, :].tolist() == pytest.approx([(i + 0.5) / 4 - 1 for i in range(size)])


def test_renderer_rejects_bad_input():
    with pytest.raises(ValueError, match="img_size"):
        OrthoRenderer(0)
    with pytest.raises(ValueError, match="splat_radius"):
        OrthoRenderer(8, splat_radius=-1)
    renderer = OrthoRenderer(8)
    with pytest.raises(ValueError, match=r"\(B, N, 3\)"):
        renderer.render(torch.zeros(5, 3), torch.zeros(5, 3))
    with pytest.raises(ValueError, match="rgb"):
        renderer.render(torch.zeros(1, 5, 3), torch.zeros(1, 4, 3))
    with pytest.raises(ValueError, match="valid"):
        renderer.render(torch.zeros(1, 5, 3), torch.zeros(1, 5, 3), torch.ones(1, 4, dtype=torch.bool))


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_cuda_matches_cpu():
    obs = tabletop_observation(batch=2, size=64)
    points, rgb, valid = fuse_cameras(obs, tuple(TABLETOP_CAMERAS))
    points = CubeNormalizer().to_cube(points)
    for radius in (0, 2):
        cpu = OrthoRenderer(96, radius).render(points, rgb, valid)
        cuda = OrthoRenderer(96, radius, device="cuda").render(points.cuda(), rgb.cuda(), valid.cuda())
        assert torch.equal(cuda.cpu(), cpu)
    logits = torch.randn(2, 3, 96, 96, generator=_generator())
    assert torch.equal(HeatmapTo3D(96, device="cuda")(logits.cuda()).cpu(), HeatmapTo3D(96)(logits))


# ---------------------------------------------------------------- heatmaps <-> 3D


def test_gaussian_heatmaps_follow_rvt2():
    size, sigma = 32, 1.5
    points = torch.tensor([[0.1, -0.3, 0.53], [-0.99, 0.99, 0.07]])  # no projection halfway between pixels
    heatmaps = gaussian_heatmaps(points, size, sigma)
    assert heatmaps.shape == (2, 3, size, size)
    assert torch.allclose(heatmaps.sum((-2, -1)), torch.ones(2, 3))
    uv = project_to_views(points[:, None], size)[:, 0]
    pixel = torch.arange(size, dtype=torch.float32)
    dist = ((pixel[None, None, None, :] - uv[..., 0, None, None]) ** 2
            + (pixel[None, None, :, None] - uv[..., 1, None, None]) ** 2).sqrt()
    assert (heatmaps[dist > 3 * sigma] == 0).all() and (heatmaps[dist <= 3 * sigma] > 0).all()
    peak = heatmaps.flatten(2).argmax(-1)
    assert torch.equal(peak, (uv[..., 1].round() * size + uv[..., 0].round()).long())
    with pytest.raises(ValueError, match="outside"):
        gaussian_heatmaps(torch.tensor([[2.0, 0.0, 0.0]]), size)


@pytest.mark.parametrize("img_size, grid_size", [(64, None), (224, None), (64, 40), (48, 100)])
def test_point_comes_back_from_its_heatmaps_within_one_grid_cell(img_size, grid_size):
    points = torch.rand(6, 3, generator=_generator(4)) * 1.9 - 0.95
    logits = gaussian_heatmaps(points, img_size).clamp(min=1e-12).log()
    lift = HeatmapTo3D(img_size, grid_size)
    recovered = lift(logits)
    cell = 2 / lift.grid_size
    assert (recovered - points).abs().max() <= cell


def test_heatmap_argmax_equals_the_full_grid_sweep():
    size = 24
    lift = HeatmapTo3D(size)
    for logits in (torch.randn(3, 3, size, size, generator=_generator(5)) * 4, torch.zeros(1, 3, size, size)):
        probs = logits.flatten(2).softmax(-1).view_as(logits)
        # RVT-2 style: project every grid point into every view and sample there
        c = lift.centres
        grid = torch.stack(torch.meshgrid(c, c, c, indexing="ij"), -1).view(1, -1, 3).expand(len(logits), -1, -1)
        uv = project_to_views(grid, size)  # (B, G^3, V, 2)
        scores = torch.zeros(len(logits), grid.shape[1])
        for v in range(3):
            sample_at = (uv[:, :, v] + 0.5) * (2 / size) - 1
            scores += torch.nn.functional.grid_sample(probs[:, v:v + 1], sample_at[:, None], align_corners=False,
                                                      padding_mode="border")[:, 0, 0]
        expected = grid[torch.arange(len(logits)), (scores / 3).argmax(-1)]
        assert torch.equal(lift(logits), expected)


def test_heatmap_to_3d_rejects_wrong_shapes():
    with pytest.raises(ValueError, match="32x32"):
        HeatmapTo3D(32)(torch.zeros(1, 3, 16, 16))
    with pytest.raises(ValueError, match=r"\(B, 3, H, W\)"):
        HeatmapTo3D(32)(torch.zeros(1, 2, 32, 32))


# ---------------------------------------------------------------- zoom


def test_zoom_in_and_out_are_inverse_and_cover_a_quarter_of_the_cube():
    centre = torch.tensor([[0.2, -0.4, 0.1], [0.0, 0.0, 0.0]])
    points = torch.rand(2, 50, 3, generator=_generator(6)) * 2 - 1
    assert torch.allclose(zoom_out(zoom_in(points, centre), centre), points, atol=1e-6)
    assert torch.allclose(zoom_out(zoom_in(points[:, 0], centre), centre), points[:, 0], atol=1e-6)
    edge = centre + torch.tensor([0.25, -0.25, 0.25])  # 12.5 cm of a 1 m cube
    assert torch.allclose(zoom_in(edge, centre), torch.tensor([[1.0, -1.0, 1.0]] * 2))
    assert torch.allclose(zoom_in(edge, centre, scale=2.0), torch.tensor([[0.5, -0.5, 0.5]] * 2))
    with pytest.raises(ValueError, match="scale"):
        zoom_in(points, centre, scale=0.0)


# ---------------------------------------------------------------- augmentation


def _rotation(quat_wxyz: torch.Tensor) -> np.ndarray:
    return Rotation.from_quat(quat_wxyz[..., [1, 2, 3, 0]].double().numpy()).as_matrix()


def test_augmentation_moves_cloud_and_target_together():
    gen = _generator(7)
    batch = 64
    target_pos = torch.rand(batch, 3, generator=gen) * torch.tensor([0.6, 0.8, 0.5]) + torch.tensor([-0.25, -0.4, 0.0])
    target_pos[0] = torch.tensor(DEFAULT_BOUNDS.hi) - 0.01  # near a corner: the shift must be clamped
    target_quat = torch.tensor(Rotation.random(batch, random_state=0).as_quat()[:, [3, 0, 1, 2]], dtype=torch.float32)
    local = torch.tensor([[0.05, 0.0, 0.0], [0.0, 0.03, 0.0], [0.0, 0.0, 0.1]])  # points fixed in the gripper frame
    attached = target_pos[:, None] + torch.einsum("bij,kj->bki", torch.tensor(_rotation(target_quat)).float(), local)
    scene = torch.rand(batch, 100, 3, generator=gen) - 0.5
    points = torch.cat([target_pos[:, None], attached, scene], 1)
    valid = torch.ones(points.shape[:2], dtype=torch.bool)
    valid[:, -1] = False

    moved, new_pos, new_quat = se3_augment(points, valid, target_pos, target_quat, generator=_generator(8))
    again = se3_augment(points, valid, target_pos, target_quat, generator=_generator(8))
    assert all(torch.equal(a, b) for a, b in zip((moved, new_pos, new_quat), again))

    assert torch.allclose(moved[:, 0], new_pos, atol=1e-6)  # the target stays on its point of the cloud
    new_attached = new_pos[:, None] + torch.einsum("bij,kj->bki", torch.tensor(_rotation(new_quat)).float(), local)
    assert torch.allclose(moved[:, 1:4], new_attached, atol=1e-5)  # and keeps its orientation relative to it
    # rigid: pairwise distances inside the cloud are unchanged
    def distances(x):
        return (x[:, :, None] - x[:, None]).norm(dim=-1)

    assert torch.allclose(distances(moved[:, :-1]), distances(points[:, :-1]), atol=1e-5)
    assert torch.equal(moved[:, -1], points[:, -1])  # invalid points are left alone
    lo, hi = torch.tensor(DEFAULT_BOUNDS.lo), torch.tensor(DEFAULT_BOUNDS.hi)
    assert ((new_pos >= lo) & (new_pos <= hi)).all()
    assert (new_pos - target_pos).abs().max() <= 0.125 + 1e-6
    relative = Rotation.from_matrix(_rotation(new_quat)) * Rotation.from_matrix(_rotation(target_quat)).inv()
    rotvec = relative.as_rotvec()
    assert np.abs(rotvec[:, :2]).max() < 1e-5  # yaw only
    assert np.abs(rotvec[:, 2]).max() <= math.radians(45) + 1e-5
    assert np.abs(rotvec[:, 2]).max() > math.radians(30)  # the range is used, not just small angles
    assert (new_quat[:, 0] >= 0).all()


def test_a_window_shares_one_augmentation():
    """Stage 2: the steps of a window move by one rigid motion, so the scenes in its memory stay aligned."""
    window, windows = 4, 8
    gen = _generator(11)
    scene = torch.rand(windows, 1, 50, 3, generator=gen) - 0.5
    points = scene.expand(-1, window, -1, -1).reshape(windows * window, 50, 3)  # one static scene per window
    target_pos = (torch.rand(windows * window, 3, generator=gen) - 0.5) * 0.6  # a different target per step
    target_quat = torch.tensor([[1.0, 0.0, 0.0, 0.0]]).expand(windows * window, 4)
    valid = torch.ones(points.shape[:2], dtype=torch.bool)
    moved, new_pos, new_quat = se3_augment(points, valid, target_pos, target_quat, generator=_generator(12),
                                           group_size=window)
    moved = moved.view(windows, window, 50, 3)
    assert torch.allclose(moved, moved[:, :1].expand_as(moved), atol=1e-6)  # the same scene at every step
    offsets = (new_pos.view(windows, window, 3)[:, :, None] - moved[:, :, :1]).norm(dim=-1)
    assert torch.allclose(offsets, (target_pos.view(windows, window, 3)[:, :, None]
                                    - scene.expand(-1, window, -1, -1)[:, :, :1]).norm(dim=-1), atol=1e-5)
    assert torch.allclose(new_quat.view(windows, window, 4), new_quat.view(windows, window, 4)[:, :1], atol=1e-6)
    lo, hi = DEFAULT_BOUNDS.tensors(new_pos)
    assert ((new_pos >= lo - 1e-6) & (new_pos <= hi + 1e-6)).all()
    # Per step (group_size=1) the steps of a window move differently: what the per-window draw prevents.
    per_step = se3_augment(points, valid, target_pos, target_quat, generator=_generator(12))[0].view_as(moved)
    assert not torch.allclose(per_step, per_step[:, :1].expand_as(per_step), atol=1e-3)
    with pytest.raises(ValueError, match="group_size=3 must be >= 1 and divide the batch size 32"):
        se3_augment(points, valid, target_pos, target_quat, group_size=3)


def test_augmentation_with_zero_ranges_is_the_identity():
    points = torch.rand(2, 10, 3, generator=_generator(9)) - 0.5
    pos = torch.zeros(2, 3)
    quat = torch.tensor([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    moved, new_pos, new_quat = se3_augment(points, torch.ones(2, 10, dtype=torch.bool), pos, quat,
                                           trans_range=0.0, yaw_range_deg=0.0)
    assert torch.allclose(moved, points) and torch.equal(new_pos, pos) and torch.allclose(new_quat, quat)
    with pytest.raises(ValueError, match="trans_range"):
        se3_augment(points, torch.ones(2, 10, dtype=torch.bool), pos, quat, trans_range=-1.0)
