"""Applying the Colosseum factors to a MemoryBench scene.

:class:`ScenePerturbation` is what ``MemoryBenchEnv`` holds for its ``perturbation=`` argument. The env calls
it at four points, and no other task code knows about factors:

- ``note_reset(seed)`` at the top of ``reset``: keys this episode's draw;
- ``object_scale(name)`` while the task builds its objects (``mo_size`` / ``ro_size``);
- ``load_scene(env)`` once the task objects are built: checks the configured objects exist, builds the
  distractors and the backdrop walls;
- ``initialize_episode(env)`` once the task has placed its objects: places the distractors and sets masses,
  friction, colours, textures, light colour and camera poses.

Visual factors need a renderer: in an env made with ``render_backend="none"`` they change nothing (there is
nothing to see), and the physical and geometry factors still apply.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np
import sapien
import sapien.physx as physx
import sapien.render
import torch

from mani_skill.utils.registration import REGISTERED_ENVS
from mani_skill.utils.structs.actor import Actor
from mani_skill.utils.structs.articulation import Articulation
from mani_skill.utils.structs.pose import Pose

from sam2act_ms.geometry.rotation import euler_xyz_to_quaternion, yaw_quaternion

from tasks.perturbations.config import TaskPerturbationConfig, load_task_config
from tasks.perturbations.factors import GEOMETRY_FACTORS, parse_factor_names, resolve_factors
from tasks.perturbations.sampling import DistractorSpec, EpisodePerturbation, draw_episode
from tasks.perturbations.textures import texture_path

# Backdrop: four textured walls around the table (visual only, no physics), standing on the floor.
FLOOR_Z = -0.9196429  # TableSceneBuilder's ground altitude
WALL_HALF_EXTENT = 1.6  # walls at x = +-1.6 and y = +-1.6 m
WALL_TOP_Z = 1.8
WALL_TILE = 0.6  # metres per texture repeat on the walls
TABLE_TEXTURE_REPEAT = 4  # the table top's UVs span the texture once; tile it for a sensible scale
FLOOR_TEXTURE_REPEAT = 4  # the floor repeats its texture every 4 m; tile it to repeat every metre
_UPRIGHT = sapien.Pose(q=[0.7071068, 0.0, 0.7071068, 0.0])  # SAPIEN cylinders run along x: stand them up

_TEXTURES: dict[tuple[int, int], sapien.render.RenderTexture2D] = {}


def registered_env_id(env_cls: type) -> str:
    ids = [uid for uid, spec in REGISTERED_ENVS.items() if spec.cls is env_cls]
    if len(ids) != 1:
        raise ValueError(f"{env_cls.__name__} is registered as {ids or 'nothing'}; perturbations need one env id")
    return ids[0]


def render_texture(index: int, repeat: int = 1) -> sapien.render.RenderTexture2D:
    """The library texture as a SAPIEN texture, loaded once per process."""
    key = (index, repeat)
    if key not in _TEXTURES:
        _TEXTURES[key] = sapien.render.RenderTexture2D(str(texture_path(index, repeat)))
    return _TEXTURES[key]


def scene_object(env, name: str) -> Actor | Articulation:
    if name in env.scene.actors:
        return env.scene.actors[name]
    if name in env.scene.articulations:
        return env.scene.articulations[name]
    raise ValueError(f"{type(env).__name__}: the Colosseum config names {name!r}, which is not in the scene; "
                     f"actors: {sorted(env.scene.actors)}, articulations: {sorted(env.scene.articulations)}")


def render_parts(obj: Actor | Articulation) -> list:
    """Every render mesh part of an actor or of all links of an articulation (each holds its material)."""
    entities = [link._objs[0].entity for link in obj.get_links()] if isinstance(obj, Articulation) else obj._objs
    parts = []
    for entity in entities:
        body = entity.find_component_by_type(sapien.render.RenderBodyComponent)
        if body is not None:
            for shape in body.render_shapes:
                parts.extend(shape.parts)
    return parts


def dynamic_bodies(obj: Actor | Articulation) -> list:
    """The simulated rigid bodies of an object: an actor's body, or an articulation's movable links."""
    if isinstance(obj, Articulation):
        return [link._bodies[0] for link in obj.get_links() if link.name != obj.root.name]
    bodies = [b for b in obj._bodies if isinstance(b, physx.PhysxRigidDynamicComponent) and not b.kinematic]
    if not bodies:
        raise ValueError(f"{obj.name} is static or kinematic: it has no mass or friction to perturb")
    return bodies


def _paint(parts: Sequence, rgb: Sequence[float], texture: sapien.render.RenderTexture2D | None) -> None:
    """Make ``parts`` a plain colour (texture None) or a texture, dropping any normal/roughness/metal maps."""
    for part in parts:
        material = part.material
        material.set_base_color_texture(texture)
        material.set_normal_texture(None)
        material.set_roughness_texture(None)
        material.set_metallic_texture(None)
        # SAPIEN uploads a material when its base colour is set, not when only its textures change.
        material.set_base_color([*rgb, 1.0])


def set_color(parts: Sequence, rgb: Sequence[float]) -> None:
    _paint(parts, rgb, None)


def set_texture(parts: Sequence, texture: sapien.render.RenderTexture2D) -> None:
    """Put ``texture`` on ``parts`` (in SAPIEN's shaders it replaces the base colour)."""
    _paint(parts, (1.0, 1.0, 1.0), texture)


class ScenePerturbation:
    """The factors of one env, its task's Colosseum config, and what the factors add to the scene."""

    def __init__(self, env_id: str, factors: tuple[str, ...] = (), config: TaskPerturbationConfig | None = None):
        if factors and config is None:
            raise ValueError("factors need the task's Colosseum config")
        self.env_id = env_id
        self.factors = factors
        self.config = config
        self._unseeded_resets = 0
        self._draw_key: tuple[int, int] | None = None
        self._draw = EpisodePerturbation()
        self._distractors: list[Actor] = []
        self._backdrop: list = []  # render parts of the backdrop walls

    @classmethod
    def for_env(cls, env_id: str, perturbation: str | Sequence[str] | None,
                config_path: str | Path | None = None) -> "ScenePerturbation":
        """Validate ``perturbation`` for ``env_id`` (unknown and not-applicable names raise)."""
        if not parse_factor_names(perturbation):
            return cls(env_id)
        config = load_task_config(env_id, config_path)
        applicable, reasons = config.applicability()
        return cls(env_id, resolve_factors(perturbation, env_id, applicable, reasons), config)

    @property
    def rebuilds_scene(self) -> bool:
        """Whether the factors change what is built, so every reset has to reconfigure the scene."""
        return bool(GEOMETRY_FACTORS & set(self.factors))

    def check_env_kwargs(self, kwargs: dict[str, Any]) -> dict[str, Any]:
        """``kwargs`` of the env's constructor with ``reconfiguration_freq=1`` where the factors need it."""
        if not self.factors:
            return kwargs
        if kwargs.get("num_envs", 1) != 1:
            raise ValueError(f"perturbations need num_envs=1 (materials and geometry are per scene), "
                             f"got num_envs={kwargs['num_envs']}")
        if self.rebuilds_scene:
            if kwargs.get("reconfiguration_freq") not in (None, 1):
                raise ValueError(f"{sorted(GEOMETRY_FACTORS & set(self.factors))} rebuild the scene every episode "
                                 f"and need reconfiguration_freq=1, got {kwargs['reconfiguration_freq']}")
            kwargs = dict(kwargs, reconfiguration_freq=1)
        return kwargs

    # ------------------------------------------------------------------ the episode's draw
    def note_reset(self, seed) -> None:
        """Count resets without a seed, so that each one draws anew while ``reset(seed=s)`` always draws the same."""
        self._unseeded_resets = 0 if seed is not None else self._unseeded_resets + 1

    def draw(self, env) -> EpisodePerturbation:
        """This episode's draw, keyed by (episode seed, resets without a seed since the last seeded one)."""
        if not self.factors:
            return self._draw
        key = (int(env._episode_seed[0]), self._unseeded_resets)
        if key != self._draw_key:
            self._draw = draw_episode(self.config, self.factors, *key)
            self._draw_key = key
        return self._draw

    def object_scale(self, env, name: str) -> float:
        """Scale factor of object ``name`` this episode (1.0 unless ``mo_size`` / ``ro_size`` draws it)."""
        return self.draw(env).scales.get(name, 1.0)

    # ------------------------------------------------------------------ scene building (reconfiguration)
    def load_scene(self, env) -> None:
        self._distractors, self._backdrop = [], []
        if not self.factors:
            return
        for name in (*self.config.manipulated.objects, *self.config.receiving.objects):
            scene_object(env, name)
        draw = self.draw(env)
        self._distractors = [_build_distractor(env.scene, spec, i) for i, spec in enumerate(draw.distractors)]
        if "background_texture" in self.factors and env.scene.can_render():
            self._backdrop = _build_backdrop(env.scene)

    # ------------------------------------------------------------------ per episode
    def initialize_episode(self, env) -> None:
        if not self.factors:
            return
        draw = self.draw(env)
        for actor, spec in zip(self._distractors, draw.distractors):
            _place_distractor(actor, spec)
        for name, mass in draw.masses.items():
            for body in dynamic_bodies(scene_object(env, name)):
                # Keep the inertia consistent with the new mass (same shape, scaled density).
                body.set_inertia(np.asarray(body.inertia) * (mass / body.mass))
                body.set_mass(mass)
        if draw.friction is not None:
            material = physx.PhysxMaterial(draw.friction, draw.friction, 0.0)
            for name in self.config.manipulated.objects:
                for body in dynamic_bodies(scene_object(env, name)):
                    for shape in body.collision_shapes:
                        shape.set_physical_material(material)
        if env.scene.can_render():
            self._apply_visual(env, draw)

    def _apply_visual(self, env, draw: EpisodePerturbation) -> None:
        for name, rgb in draw.colors.items():
            set_color(render_parts(scene_object(env, name)), rgb)
        for name, index in draw.textures.items():
            set_texture(render_parts(scene_object(env, name)), render_texture(index))
        table = render_parts(env.table_scene.table)
        if draw.table_color is not None:
            set_color(table, draw.table_color)
        if draw.table_texture is not None:
            set_texture(table, render_texture(draw.table_texture, TABLE_TEXTURE_REPEAT))
        if draw.background_texture is not None:
            set_texture(render_parts(env.table_scene.ground), render_texture(draw.background_texture,
                                                                               FLOOR_TEXTURE_REPEAT))
            set_texture(self._backdrop, render_texture(draw.background_texture))
        if draw.light_color is not None:
            for sub_scene in env.scene.sub_scenes:
                for entity in sub_scene.entities:
                    for component in entity.components:
                        if isinstance(component, sapien.render.RenderLightComponent):
                            component.color = list(draw.light_color)
        for uid, offset in draw.camera_offsets.items():
            config = env._sensor_configs[uid]
            if config.mount is not None:
                raise ValueError(f"camera_pose perturbs static cameras only; {uid!r} is mounted")
            base = config.pose.sp
            delta = sapien.Pose(q=euler_xyz_to_quaternion(torch.tensor(offset.euler, dtype=torch.float64)).numpy())
            camera = env._sensors[uid].camera
            camera.set_local_pose(sapien.Pose(base.p + np.asarray(offset.position), base.q) * delta)
            # GPU-sim cameras cache their matrices; CPU ones read the pose from SAPIEN.
            camera._cached_extrinsic_matrix = camera._cached_model_matrix = None


def _build_distractor(scene, spec: DistractorSpec, index: int) -> Actor:
    builder = scene.create_actor_builder()
    material = sapien.render.RenderMaterial(base_color=[*spec.color, 1.0], roughness=0.6)
    if spec.shape == "box":
        builder.add_box_collision(half_size=spec.dims)
        builder.add_box_visual(half_size=spec.dims, material=material)
    elif spec.shape == "sphere":
        builder.add_sphere_collision(radius=spec.dims[0])
        builder.add_sphere_visual(radius=spec.dims[0], material=material)
    elif spec.shape == "cylinder":
        builder.add_cylinder_collision(_UPRIGHT, radius=spec.dims[0], half_length=spec.dims[1])
        builder.add_cylinder_visual(_UPRIGHT, radius=spec.dims[0], half_length=spec.dims[1], material=material)
    elif spec.shape == "capsule":
        builder.add_capsule_collision(radius=spec.dims[0], half_length=spec.dims[1])
        builder.add_capsule_visual(radius=spec.dims[0], half_length=spec.dims[1], material=material)
    else:
        raise ValueError(f"unknown distractor shape {spec.shape!r}")
    builder.initial_pose = _distractor_pose(spec)
    return builder.build(name=f"distractor_{index}")


def _distractor_pose(spec: DistractorSpec) -> sapien.Pose:
    q = yaw_quaternion(torch.tensor(spec.yaw, dtype=torch.float64)).numpy()
    return sapien.Pose([spec.xy[0], spec.xy[1], spec.rest_height], q)


def _place_distractor(actor: Actor, spec: DistractorSpec) -> None:
    actor.set_pose(Pose.create(_distractor_pose(spec)))
    zero = np.zeros((1, 3), dtype=np.float32)
    actor.set_linear_velocity(zero)
    actor.set_angular_velocity(zero)


def _build_backdrop(scene) -> list:
    """Four inward-facing walls around the table; their render parts, to retexture every episode."""
    h, z0, z1 = WALL_HALF_EXTENT, FLOOR_Z, WALL_TOP_Z
    parts = []
    for sub_scene in scene.sub_scenes:
        body = sapien.render.RenderBodyComponent()
        for inward in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            normal = np.array([inward[0], inward[1], 0.0])
            along = np.array([-inward[1], inward[0], 0.0])  # normal x along = +z: counter-clockwise from inside
            centre = -h * normal
            corners = [centre - h * along + [0, 0, z0], centre + h * along + [0, 0, z0],
                       centre + h * along + [0, 0, z1], centre - h * along + [0, 0, z1]]
            u, v = 2 * h / WALL_TILE, (z1 - z0) / WALL_TILE
            material = sapien.render.RenderMaterial(base_color=[1.0, 1.0, 1.0, 1.0], roughness=0.9)
            wall = sapien.render.RenderShapeTriangleMesh(
                vertices=np.asarray(corners, dtype=np.float32),
                triangles=np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32),
                normals=np.tile(normal, (4, 1)).astype(np.float32),
                uvs=np.array([[0, v], [u, v], [u, 0], [0, 0]], dtype=np.float32),
                material=material,
            )
            body.attach(wall)
            parts.extend(wall.parts)
        entity = sapien.Entity()
        entity.name = "backdrop"
        entity.add_component(body)
        sub_scene.add_entity(entity)
    return parts
