"""Shared pieces of The Colosseum tasks: the base env (variation-dependent instructions, RLBench success
conditions evaluated on the current state) and small builders for primitive-made scenes.

Every task file subclasses :class:`ColosseumEnv` and reads top to bottom: ``_load_task_objects`` builds its
objects from primitives, ``_initialize_task`` places them for the episode (its randomizations draw from
``self._batched_episode_rng``, so a seed fixes the scene) and ``evaluate`` returns RLBench's success condition.
"""
from __future__ import annotations

from typing import Any, Callable, ClassVar, Sequence

import numpy as np
import sapien
import sapien.physx as physx
import torch

from mani_skill.utils.building import actors
from mani_skill.utils.structs.actor import Actor
from mani_skill.utils.structs.pose import Pose

from sam2act_ms.geometry.rotation import yaw_quaternion
from tasks.base import TabletopTaskEnv

# Named colours of The Colosseum's colour library (colosseum/variations/const.py) that RLBench's colour
# variations use; tasks whose variation is a colour take theirs from here.
COLORS: dict[str, tuple[float, float, float]] = {
    "red": (1.0, 0.0, 0.0), "green": (0.0, 0.5, 0.0), "blue": (0.0, 0.0, 1.0), "yellow": (1.0, 1.0, 0.0),
    "cyan": (0.0, 1.0, 1.0), "magenta": (1.0, 0.0, 1.0), "orange": (1.0, 0.5, 0.0), "purple": (0.5, 0.0, 0.5),
    "white": (1.0, 1.0, 1.0), "black": (0.0, 0.0, 0.0), "navy": (0.0, 0.0, 0.5), "teal": (0.0, 0.5, 0.5),
}


class ColosseumEnv(TabletopTaskEnv):
    """Base class of The Colosseum tasks.

    Subclasses set ``VARIATION_NAMES`` (RLBench's variations of the task, e.g. the drawer or the target colour;
    ``NUM_VARIATIONS`` is their number) and ``INSTRUCTION``, a template whose ``{}`` takes the variation's name,
    and implement ``_load_task_objects``, ``_initialize_task`` and ``evaluate``.
    """

    VARIATION_NAMES: ClassVar[tuple[str, ...]] = ("",)

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        cls.NUM_VARIATIONS = len(cls.VARIATION_NAMES)

    @property
    def instruction(self) -> str:
        """The instruction of the first env's episode (names its variation, as RLBench's do)."""
        return self.instructions()[0]

    def instructions(self) -> list[str]:
        """One instruction per env, for the episode's variation."""
        return [self.INSTRUCTION.format(self.VARIATION_NAMES[int(v)]) for v in self._variation.cpu()]

    def uniform(self, env_idx: torch.Tensor, low: float, high: float) -> torch.Tensor:
        """(len(env_idx),) float32 draws from each env's episode RNG, uniform in [low, high)."""
        values = self._batched_episode_rng[env_idx].uniform(low, high)
        return torch.as_tensor(np.asarray(values, dtype=np.float32).reshape(len(env_idx)), device=self.device)

    def uniform_position(self, env_idx: torch.Tensor, x_range: tuple[float, float], y_range: tuple[float, float],
                         z: float = 0.0) -> torch.Tensor:
        """(len(env_idx), 3) float32 positions at height ``z``: x drawn uniform in ``x_range``, then y in
        ``y_range`` (see :meth:`uniform`)."""
        xyz = torch.zeros(len(env_idx), 3, device=self.device)
        xyz[:, 0], xyz[:, 1] = self.uniform(env_idx, *x_range), self.uniform(env_idx, *y_range)
        xyz[:, 2] = z
        return xyz

    def permutation(self, env_idx: torch.Tensor, n: int) -> torch.Tensor:
        """(len(env_idx), n) long: a random permutation of 0..n-1 per env, from its episode RNG."""
        rows = [rng.permutation(n) for rng in self._batched_episode_rng[env_idx]]
        return torch.as_tensor(np.stack(rows), dtype=torch.long, device=self.device)


# ---------------------------------------------------------------------- poses
def named_target_success(env: ColosseumEnv, obj: Actor, obj_half_z: float, target_half: float
                         ) -> dict[str, torch.Tensor]:
    """``evaluate()`` of a task whose variation names one of ``env.targets``, flat squares of half side
    ``target_half`` x their scale: success when ``obj``'s centre lies over the named target and ``obj`` rests on the
    table (its centre within 1 cm of ``obj_half_z``), plus the xy distance to the target and the variation."""
    k = env._variation
    half = target_half * torch.tensor([env.object_scale(f"target_{i}") for i in range(len(env.targets))],
                                      device=env.device)[k]
    d = obj.pose.p - named_target_center(env)
    on = (d[:, :2].abs() <= half[:, None]).all(dim=1)
    resting = obj.pose.p[:, 2] < obj_half_z + 0.01
    return dict(success=on & resting, distance=torch.linalg.norm(d[:, :2], dim=1), variation=k.clone())


def build_named_targets(env: ColosseumEnv, target_half: float, initial_xy: Sequence[Sequence[float]]) -> list[Actor]:
    """The targets ``named_target_success`` reads: one flat kinematic square ``target_<k>`` (half side
    ``target_half`` x its scale, no collision) per variation, in the variation's colour, at ``initial_xy[k]`` on
    the table until the episode places it."""
    targets = []
    for k, name in enumerate(env.VARIATION_NAMES):
        st = env.object_scale(f"target_{k}")
        targets.append(actors.build_box(
            env.scene, half_sizes=[target_half * st, target_half * st, 0.001], color=[*COLORS[name], 1.0],
            name=f"target_{k}", body_type="kinematic", add_collision=False,
            initial_pose=sapien.Pose([*initial_xy[k], 0.001])))
    return targets


def place_named_targets(env: ColosseumEnv, centre: torch.Tensor, offsets: torch.Tensor) -> None:
    """Put target ``k`` of ``env.targets`` flat on the table at (B, 3) ``centre`` moved by (B, K, 2) ``offsets[:, k]``
    in xy."""
    for k, target in enumerate(env.targets):
        xyz = centre.clone()
        xyz[:, :2] += offsets[:, k]
        xyz[:, 2] = 0.001
        place(target, xyz)


def named_target_center(env: ColosseumEnv) -> torch.Tensor:
    """(num_envs, 3) world centre of the target in ``env.targets`` the episode's variation names."""
    return torch.stack([t.pose.p for t in env.targets], dim=1)[torch.arange(env.num_envs), env._variation]


def rotate_z(xy: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """(B, 2) vectors rotated by (B,) yaw angles about z."""
    c, s = torch.cos(yaw), torch.sin(yaw)
    return torch.stack([c * xy[:, 0] - s * xy[:, 1], s * xy[:, 0] + c * xy[:, 1]], dim=1)


def place(obj, xyz: torch.Tensor, q: torch.Tensor | None = None) -> None:
    """Put an actor (at rest) or an articulation's root at (B, 3) ``xyz`` with (B, 4) wxyz orientation ``q``
    (default upright, yaw 0; see :func:`~sam2act_ms.geometry.rotation.yaw_quaternion`)."""
    b = xyz.shape[0]
    if q is None:
        q = yaw_quaternion(torch.zeros(b, device=xyz.device))
    pose = Pose.create_from_pq(xyz, q)
    if isinstance(obj, Actor):
        obj.set_pose(pose)
        obj.set_linear_velocity(torch.zeros(b, 3, device=xyz.device))
        obj.set_angular_velocity(torch.zeros(b, 3, device=xyz.device))
    else:
        obj.set_root_pose(pose)
        obj.set_qvel(torch.zeros(b, obj.max_dof, device=xyz.device))


def in_box(p: torch.Tensor, center: torch.Tensor, half: Sequence[float] | torch.Tensor,
           yaw: torch.Tensor | None = None) -> torch.Tensor:
    """(B,) bool: points (B, 3) inside boxes of half extents ``half`` centred at (B, 3) ``center``, turned by
    (B,) ``yaw`` about z."""
    d = p - center
    if yaw is not None:
        d = torch.cat([rotate_z(d[:, :2], -yaw), d[:, 2:]], dim=1)
    half = torch.as_tensor(half, dtype=p.dtype, device=p.device)
    return (d.abs() <= half).all(dim=1)


# ---------------------------------------------------------------------- builders
def material(rgb: Sequence[float], roughness: float = 0.6, metallic: float = 0.0) -> sapien.render.RenderMaterial:
    return sapien.render.RenderMaterial(base_color=[*rgb[:3], 1.0], roughness=roughness, metallic=metallic)


def add_box(builder, centre: Sequence[float], half: Sequence[float], mat: sapien.render.RenderMaterial,
            scale: float = 1.0, collision: bool = True, q: Sequence[float] = (1.0, 0.0, 0.0, 0.0)) -> None:
    """A box part (visual, and collision unless ``collision`` is False) on an actor or link builder, with its
    centre and half extents scaled by ``scale`` about the builder's origin."""
    pose = sapien.Pose([c * scale for c in centre], list(q))
    half = [h * scale for h in half]
    if collision:
        builder.add_box_collision(pose, half_size=half)
    builder.add_box_visual(pose, half_size=half, material=mat)


UPRIGHT = sapien.Pose(q=[0.7071068, 0.0, 0.7071068, 0.0])
"""SAPIEN cylinders and capsules run along their local x axis: this turns them upright."""


def add_cylinder(builder, centre: Sequence[float], radius: float, half_length: float,
                 mat: sapien.render.RenderMaterial, scale: float = 1.0, axis: sapien.Pose = UPRIGHT,
                 collision: bool = True, physical: physx.PhysxMaterial | None = None, density: float = 1000.0) -> None:
    """A cylinder part along ``axis`` (default upright) at ``centre``, all scaled by ``scale``; ``physical`` and
    ``density`` (kg/m^3) set its collision shape's friction and mass."""
    pose = sapien.Pose([c * scale for c in centre]) * axis
    if collision:
        builder.add_cylinder_collision(pose, radius=radius * scale, half_length=half_length * scale,
                                       material=physical, density=density)
    builder.add_cylinder_visual(pose, radius=radius * scale, half_length=half_length * scale, material=mat)


def ring_of_boxes(builder, centre: Sequence[float], radius: float, tube: float, segments: int,
                  mat: sapien.render.RenderMaterial, scale: float = 1.0) -> None:
    """A horizontal ring (a torus of ``segments`` boxes, ``tube`` half thickness) of mean ``radius``."""
    half_len = radius * np.tan(np.pi / segments) + tube * 0.5
    for k in range(segments):
        a = 2 * np.pi * k / segments
        q = [np.cos(a / 2), 0.0, 0.0, np.sin(a / 2)]
        c = [centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a), centre[2]]
        add_box(builder, c, [tube, half_len, tube], mat, scale, q=q)


def build_fixture(scene, name: str, parts, initial_xyz: Sequence[float]) -> Actor:
    """A kinematic actor (fixed in the scene, moved between episodes) from ``parts(builder)``, a function adding
    its shapes."""
    builder = scene.create_actor_builder()
    parts(builder)
    builder.initial_pose = sapien.Pose(list(initial_xyz))
    return builder.build_kinematic(name=name)


def build_dynamic(scene, name: str, parts, initial_xyz: Sequence[float]) -> Actor:
    """A dynamic actor from ``parts(builder)`` (density 1000 kg/m^3, SAPIEN's default)."""
    builder = scene.create_actor_builder()
    parts(builder)
    builder.initial_pose = sapien.Pose(list(initial_xyz))
    return builder.build(name=name)


def add_link(builder, name: str, parts: Callable[[Any], None], parent=None):
    """A link ``name`` of an articulation builder, the child of link builder ``parent`` (None: the root link), with
    the shapes ``parts(link)`` adds; its joint is still to be set."""
    link = builder.create_link_builder(parent)
    link.set_name(name)
    parts(link)
    return link


def build_hinged(scene, name: str, body_parts, lid_parts, hinge: Sequence[float], open_limit: float,
                 scale: float = 1.0, damping: float = 0.3, friction: float = 0.02):
    """A fixed body and a lid on a revolute hinge along the body's y axis through ``hinge`` (body frame).

    ``body_parts(link)`` / ``lid_parts(link)`` add the shapes, the lid's in a frame at the hinge whose axes match
    the body's when shut; the lid closed points along -x from the hinge. The joint angle is 0 shut and grows as
    the lid lifts (limits [0, ``open_limit``] rad). Everything is scaled by ``scale`` about the body origin.
    """
    builder = scene.create_articulation_builder()
    body = add_link(builder, f"{name}_body", body_parts)
    lid = add_link(builder, f"{name}_lid", lid_parts, parent=body)
    lid.set_joint_name(f"{name}_hinge")
    # A revolute joint turns about its frame's x axis: turn that axis to the body's +y, so that a positive
    # angle lifts a lid lying along -x.
    to_y = [0.7071068, 0.0, 0.0, 0.7071068]
    lid.set_joint_properties(
        type="revolute", limits=[[0.0, open_limit]],
        pose_in_parent=sapien.Pose([h * scale for h in hinge], to_y),
        pose_in_child=sapien.Pose(q=to_y), friction=0.0, damping=damping,
    )
    builder.initial_pose = sapien.Pose([0.0, 0.0, 0.0])
    articulation = builder.build(name=name, fix_root_link=True)
    articulation.joints_map[f"{name}_hinge"].set_friction(friction)
    return articulation
