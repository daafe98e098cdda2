"""Multi-view observation geometry: RGB-D fusion, orthographic virtual views, heatmaps <-> 3D, zoom, augmentation.

Pipeline (world metres -> cube -> views -> heatmaps -> cube -> world)::

    points, rgb, valid = fuse_cameras(obs, cameras)
    valid = crop_to_bounds(points, valid, bounds)
    cube, renderer, lift = CubeNormalizer(bounds), OrthoRenderer(224, splat_radius=1), HeatmapTo3D(224)
    images = renderer.render(cube.to_cube(points), rgb, valid)                    # (B, 3, 10, 224, 224)
    coarse = lift(coarse_logits)                                                  # (B, 3) cube
    fine_images = renderer.render(zoom_in(cube.to_cube(points), coarse), rgb, valid)
    target_world = cube.to_world(zoom_out(lift(fine_logits), coarse))             # (B, 3) metres

Conventions (view axes, pixel centres, depth, background values) are in ``views`` and ``renderer``.
Rotations (quaternions, matrices, Euler angles, yaw, RVT-2's bins) are in ``rotation``, the project's one rotation
module (torch only: the task pack uses it too).
"""
from .augment import se3_augment
from .heatmap import HeatmapTo3D, gaussian_heatmaps, grid_cell_centres, project_to_views
from .pointcloud import DEFAULT_BOUNDS, CubeNormalizer, SceneBounds, crop_to_bounds, fuse_cameras, unproject_depth
from .renderer import BACKGROUND_DEPTH, NUM_RENDER_CHANNELS, OrthoRenderer
from .rotation import quat_multiply
from .views import VIEWS, pixel_indices, unproject_from_views, view_depths
from .zoom import DEFAULT_ZOOM, zoom_in, zoom_out

__all__ = [
    "SceneBounds", "DEFAULT_BOUNDS", "fuse_cameras", "unproject_depth", "crop_to_bounds", "CubeNormalizer",
    "VIEWS", "NUM_RENDER_CHANNELS", "BACKGROUND_DEPTH", "OrthoRenderer",
    "project_to_views", "view_depths", "unproject_from_views", "pixel_indices",
    "gaussian_heatmaps", "grid_cell_centres", "HeatmapTo3D",
    "DEFAULT_ZOOM", "zoom_in", "zoom_out",
    "quat_multiply", "se3_augment",
]
