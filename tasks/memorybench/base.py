"""Shared scene pieces of the MemoryBench tasks: the push button every task has, on top of the pack's
:class:`tasks.base.TabletopTaskEnv` (Panda on the table, five cameras, the variation choice and latched subgoal
flags polled at every physics step).

Each task file subclasses :class:`MemoryBenchEnv` and reads top to bottom: ``_load_task_objects`` builds its
objects, ``_initialize_task`` places them for the episode's variation, ``_subgoal_conditions`` says what each
subgoal means right now. The base class latches those conditions after every physics step, in order where the task
asks for it, so a button press that lasts a few milliseconds is never missed.
"""
from __future__ import annotations

from typing import Sequence

import gymnasium as gym
import numpy as np
import sapien
import torch

from mani_skill.utils.structs.articulation import Articulation
from mani_skill.utils.structs.pose import Pose

from sam2act_ms.geometry.rotation import quaternion_to_matrix

from tasks.base import CAMERA_NAMES, DEFAULT_CAMERA_SIZE, TabletopTaskEnv  # noqa: F401

# Button geometry (metres). Pressed means the cap moved down more than 3 mm, as in MemoryBench.
BUTTON_BASE_HALF = (0.045, 0.045, 0.012)
BUTTON_CAP_RADIUS = 0.026
BUTTON_CAP_HALF_HEIGHT = 0.012
BUTTON_TRAVEL = 0.015
BUTTON_PRESS_DEPTH = 0.003
# Where the button is re-sampled every episode (x range, y range), clear of every task's other objects.
BUTTON_REGION = ((-0.12, 0.10), (-0.34, -0.24))


def build_button(scene, name: str = "button", scale: float = 1.0) -> Articulation:
    """A spring-return push button: a fixed base and a cap on a vertical prismatic joint held up by a drive.

    The joint coordinate is 0 at rest and negative when pressed (limits [-travel, 0]). ``scale`` scales the
    geometry; the travel and the press depth stay the same.
    """
    base_half = np.multiply(BUTTON_BASE_HALF, scale)
    cap_radius, cap_half_height = BUTTON_CAP_RADIUS * scale, BUTTON_CAP_HALF_HEIGHT * scale
    builder = scene.create_articulation_builder()
    base = builder.create_link_builder()
    base.set_name("button_base")
    base_pose = sapien.Pose([0, 0, base_half[2]])
    base_mat = sapien.render.RenderMaterial(base_color=[0.15, 0.15, 0.17, 1.0], roughness=0.6)
    base.add_box_collision(base_pose, half_size=base_half)
    base.add_box_visual(base_pose, half_size=base_half, material=base_mat)

    cap = builder.create_link_builder(base)
    cap.set_name("button_cap")
    cap_mat = sapien.render.RenderMaterial(base_color=[0.85, 0.1, 0.1, 1.0], roughness=0.4)
    # Cylinders in SAPIEN run along their local x axis: turn them upright.
    upright = sapien.Pose(q=[0.7071068, 0, 0.7071068, 0])
    cap.add_cylinder_collision(upright, radius=cap_radius, half_length=cap_half_height)
    cap.add_cylinder_visual(upright, radius=cap_radius, half_length=cap_half_height, material=cap_mat)
    cap.set_joint_name("button_joint")
    # The prismatic joint slides along the joint frame's x axis: rotate that axis to world +z.
    z_up = sapien.Pose(q=[0.7071068, 0, -0.7071068, 0])
    cap_rest_z = 2 * base_half[2] + cap_half_height
    cap.set_joint_properties(
        type="prismatic",
        limits=[[-BUTTON_TRAVEL, 0.0]],
        pose_in_parent=sapien.Pose([0, 0, cap_rest_z], z_up.q),
        pose_in_child=sapien.Pose(q=z_up.q),
        friction=0.0,
        damping=0.0,
    )
    builder.initial_pose = sapien.Pose([sum(BUTTON_REGION[0]) / 2, sum(BUTTON_REGION[1]) / 2, 0.0])
    button = builder.build(name=name, fix_root_link=True)
    joint = button.joints_map["button_joint"]
    joint.set_drive_properties(stiffness=300.0, damping=15.0)
    joint.set_drive_target(0.0)
    return button


def button_top_height(scale: float = 1.0) -> float:
    """World z of the button cap's top surface at rest."""
    return (2 * BUTTON_BASE_HALF[2] + 2 * BUTTON_CAP_HALF_HEIGHT) * scale


class MemoryBenchEnv(TabletopTaskEnv):
    """Base class of the MemoryBench tasks: :class:`TabletopTaskEnv` plus the push button (re-placed every
    episode in ``BUTTON_REGION``).

    Subclasses set ``NUM_VARIATIONS``, ``INSTRUCTION``, ``SUBGOALS`` (latched flag names, in task order) and
    ``ORDERED_SUBGOALS``, and implement ``_load_task_objects``, ``_initialize_task``, ``_subgoal_conditions`` and
    ``variation_anchors``. They build each object named in their Colosseum config at ``self.object_scale(name)``.
    """

    PATH_INDEPENDENT_ARM = True

    # ------------------------------------------------------------------ locating fixtures (the block tasks)
    def located_blocks(self) -> list[tuple[str, float]]:
        """(actor attribute name, half size) of each block the fixtures locate; none by default."""
        return []

    def fixture_sites(self) -> torch.Tensor:
        """(num_envs, S, 2) xy of the locating fixtures' centres."""
        return torch.zeros(self.num_envs, 0, 2, device=self.device)

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict) -> None:
        if not hasattr(self, "_handled"):
            self._handled = torch.zeros(self.num_envs, len(self.located_blocks()), dtype=torch.bool,
                                        device=self.device)
        self._handled[env_idx] = False
        super()._initialize_episode(env_idx, options)

    def _after_simulation_step(self) -> None:
        self._locate_blocks()
        super()._after_simulation_step()

    def _locate_blocks(self) -> None:
        """Set every released block that has come to rest within a fixture's capture range exactly onto it.

        Where a policy sets a block down (a few millimetres either way) otherwise depends on the path it came by,
        which is the variation: after the cue the block would show it. A block never lifted is left where the
        episode put it (PutBlockBack's start jitter)."""
        sites = self.fixture_sites()
        tcp = self.agent.tcp.pose.p
        for i, (name, half) in enumerate(self.located_blocks()):
            block = getattr(self, name)
            pose = block.pose
            self._handled[:, i] |= pose.p[:, 2] > half + LIFTED_ABOVE
            distance = torch.linalg.norm(sites - pose.p[:, None, :2], dim=2)  # (B, S)
            nearest = distance.argmin(dim=1)
            site = sites[torch.arange(self.num_envs, device=self.device), nearest]
            rotation = quaternion_to_matrix(pose.q)
            square = (rotation.abs().amax(dim=1) > np.cos(np.radians(FIXTURE_ALIGN_DEG))).all(dim=1)
            resting = ((pose.p[:, 2] - half).abs() < RESTING_HEIGHT) \
                & (torch.linalg.norm(block.linear_velocity, dim=1) < RESTING_SPEED[0]) \
                & (torch.linalg.norm(block.angular_velocity, dim=1) < RESTING_SPEED[1])
            clear = torch.linalg.norm(tcp - pose.p, dim=1) > FIXTURE_CLEARANCE
            located = torch.zeros(self.num_envs, 3, device=self.device)
            located[:, :2], located[:, 2] = site, half
            off = (pose.p - located).abs().amax(dim=1) > 1e-6
            snap = self._handled[:, i] & resting & clear & square & off & (distance.amin(dim=1) < ON_SPOT_XY)
            if snap.any():  # set for every env at once (GPU sims set whole batches): the others keep theirs
                keep = ~snap[:, None]
                identity = torch.tensor([1.0, 0.0, 0.0, 0.0], device=self.device).expand(self.num_envs, 4)
                linear, angular = block.linear_velocity, block.angular_velocity
                block.set_pose(Pose.create_from_pq(torch.where(keep, pose.p, located),
                                                   torch.where(keep, pose.q, identity)))
                block.set_linear_velocity(torch.where(keep, linear, 0.0))
                block.set_angular_velocity(torch.where(keep, angular, 0.0))

    def get_state_dict(self) -> dict:
        state = super().get_state_dict()
        state["task"]["handled"] = self._handled.clone()
        return state

    def set_state_dict(self, state: dict, env_idx: torch.Tensor | None = None) -> None:
        super().set_state_dict(state, env_idx)
        handled = state.get("task", {}).get("handled")
        if handled is not None:
            self._handled[slice(None) if env_idx is None else env_idx] = torch.as_tensor(
                handled, device=self.device).bool()

    @property
    def instruction(self) -> str:
        """The standardized language instruction; it never names the answer."""
        return self.INSTRUCTION

    def _load_fixtures(self, options: dict) -> None:
        self.button = build_button(self.scene, scale=self.object_scale("button"))

    def _initialize_fixtures(self, env_idx: torch.Tensor) -> None:
        b = len(env_idx)
        rng = self._batched_episode_rng[env_idx]
        bx = rng.uniform(*BUTTON_REGION[0])
        by = rng.uniform(*BUTTON_REGION[1])
        button_xyz = torch.zeros(b, 3, device=self.device)
        button_xyz[:, 0] = torch.as_tensor(bx, dtype=torch.float32, device=self.device).reshape(b)
        button_xyz[:, 1] = torch.as_tensor(by, dtype=torch.float32, device=self.device).reshape(b)
        self.button.set_root_pose(Pose.create_from_pq(button_xyz))
        self.button.set_qpos(torch.zeros(b, 1, device=self.device))
        self.button.set_qvel(torch.zeros(b, 1, device=self.device))

    def variation_anchors(self) -> torch.Tensor:
        """(num_envs, NUM_VARIATIONS, 3) world point of what must be remembered, for each variation.

        After the cue, a goal that depends on the variation moves with it: the goal ``p`` of variation ``v`` is
        ``p + anchors[j] - anchors[v]`` in variation ``j``. Open-loop evaluation scores a memory decision by which
        of these versions a prediction lies nearest."""
        raise NotImplementedError

    # Where, relative to the variation's anchor, the motions of a memory decision go (the demonstrators' waypoints:
    # tests/test_tasks.py checks them): closed-loop evaluation scores a policy's first post-cue decision by them.
    DECISION_OFFSETS: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 0.0),)

    def decision_targets(self) -> torch.Tensor:
        """(num_envs, V, K, 3): the K decision targets of every variation (``DECISION_OFFSETS`` from its anchor)."""
        offsets = torch.tensor(self.DECISION_OFFSETS, dtype=torch.float32, device=self.device)
        return self.variation_anchors()[:, :, None, :] + offsets

    # ------------------------------------------------------------------ success
    def button_pressed_now(self) -> torch.Tensor:
        """(num_envs,) bool: the cap is pushed down more than 3 mm."""
        return self.button.get_qpos()[:, 0] < -BUTTON_PRESS_DEPTH

    # ------------------------------------------------------------------ helpers for demonstrators and tests
    def block_half(self, name: str) -> float:
        """Half size of the cube ``name`` this episode (the blocks of the block tasks)."""
        return BLOCK_HALF * self.object_scale(name)

    def button_press_target(self) -> torch.Tensor:
        """(num_envs, 3) world point on top of the button cap centre."""
        p = self.button.pose.p.clone()
        p[:, 2] = button_top_height(self.object_scale("button"))
        return p


def tensor_from_choices(choices: Sequence[Sequence[float]], index: torch.Tensor, device) -> torch.Tensor:
    """Pick rows of a constant table by a (B,) long index: (B, D) float tensor."""
    table = torch.as_tensor(np.asarray(choices, dtype=np.float32), device=device)
    return table[index]


def points_on_table(xy_choices: Sequence[Sequence[float]], z: float, num_envs: int, device) -> torch.Tensor:
    """(num_envs, N, 3): the N table positions ``xy_choices`` at height ``z``, the same in every env."""
    xy = torch.as_tensor(np.asarray(xy_choices, dtype=np.float32), device=device)
    points = torch.cat([xy, torch.full((len(xy), 1), float(z), device=device)], dim=1)
    return points.expand(num_envs, -1, -1).clone()


# ---------------------------------------------------------------------- blocks and patches (PutBlockBack, RearrangeBlock)
BLOCK_HALF = 0.02
PATCH_HALF = (0.045, 0.045, 0.001)
ON_SPOT_XY = 0.03  # a block is on a patch / at a spot when its centre is this close in xy and it rests on the table
LEFT_SPOT_XY = 0.05  # a block has left a spot when its centre is farther than this
# Locating fixtures (the centre and the patches of the block tasks): a block that has been lifted and is set down
# again comes to rest exactly on the fixture's square when it lands within ON_SPOT_XY of its centre, turned within
# FIXTURE_ALIGN_DEG of square (a cube: any of its 24 square orientations), and the hand is clear of it.
FIXTURE_ALIGN_DEG = 15.0
FIXTURE_CLEARANCE = 0.08  # m from the TCP to the block centre: open fingers (4 cm + 1 cm pad) clear a corner (2.9 cm)
LIFTED_ABOVE = 0.01  # m above its resting height: the block has been picked up (the fixture acts from then on)
RESTING_HEIGHT = 0.002  # m: the block rests on the table when its centre is this close to its resting height
RESTING_SPEED = (0.01, 0.1)  # m/s, rad/s: and it moves slower than this
# The block tasks' memory decisions: hovers 7-13 cm above the block's place and the grasp / release at it.
BLOCK_DECISION_OFFSETS = ((0.0, 0.0, 0.07), (0.0, 0.0, 0.10), (0.0, 0.0, 0.13), (0.0, 0.0, 0.0))


def build_patch(scene, name: str, color: Sequence[float], xy: Sequence[float], scale: float = 1.0):
    """A flat, collision-free coloured square on the table top."""
    from mani_skill.utils.building import actors

    half = [h * scale for h in PATCH_HALF]
    return actors.build_box(scene, half_sizes=half, color=list(color), name=name, body_type="kinematic",
                            add_collision=False, initial_pose=sapien.Pose([xy[0], xy[1], half[2]]))


def build_block(scene, name: str, color: Sequence[float], xy: Sequence[float], half: float = BLOCK_HALF):
    from mani_skill.utils.building import actors

    return actors.build_cube(scene, half_size=half, color=list(color), name=name,
                             initial_pose=sapien.Pose([xy[0], xy[1], half]))


def place_blocks(block, xy: torch.Tensor, half: float = BLOCK_HALF) -> None:
    """Put ``block`` (cube of half size ``half``) upright and at rest on the table at (B, 2) positions ``xy``."""
    b = xy.shape[0]
    p = torch.zeros(b, 3, device=xy.device)
    p[:, :2] = xy
    p[:, 2] = half
    block.set_pose(Pose.create_from_pq(p))
    block.set_linear_velocity(torch.zeros(b, 3, device=xy.device))
    block.set_angular_velocity(torch.zeros(b, 3, device=xy.device))


def on_spot(block, xy: torch.Tensor, half: float = BLOCK_HALF) -> torch.Tensor:
    """(B,) bool: the block rests on the table (not lifted) with its centre within ON_SPOT_XY of ``xy`` (B, 2)."""
    p = block.pose.p
    return (torch.linalg.norm(p[:, :2] - xy, dim=1) < ON_SPOT_XY) & (p[:, 2] < half + 0.01)


def left_spot(block, xy: torch.Tensor) -> torch.Tensor:
    return torch.linalg.norm(block.pose.p[:, :2] - xy, dim=1) > LEFT_SPOT_XY


class CueStateCapture(gym.Wrapper):
    """Keeps the env state at reset (``start``) and at the first step where the button press has latched
    (``press``): the scene before and right after the memory cue."""

    def reset(self, **kwargs):
        out = self.env.reset(**kwargs)
        self.states = {"start": self.env.unwrapped.get_state_dict()}
        return out

    def step(self, action):
        out = self.env.step(action)
        if "press" not in self.states and bool(self.env.unwrapped.evaluate()["button_pressed"][0]):
            self.states["press"] = self.env.unwrapped.get_state_dict()
        return out
