"""Shared scene pieces of the MemoryBench tasks: Panda on the table, five cameras, the push button, the
variation choice and latched subgoal flags polled at every physics step.

Each task file subclasses :class:`MemoryBenchEnv` and reads top to bottom: ``_load_scene`` builds its objects,
``_initialize_episode`` places them for the episode's variation, ``_subgoal_conditions`` says what each subgoal
means right now. The base class latches those conditions after every physics step, in order where the task asks
for it, so a button press that lasts a few milliseconds is never missed.
"""
from __future__ import annotations

from typing import Any, ClassVar, Sequence

import gymnasium as gym
import numpy as np
import sapien
import torch

from mani_skill.agents.robots import Panda
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils import sapien_utils
from mani_skill.utils.scene_builder.table import TableSceneBuilder
from mani_skill.utils.structs.articulation import Articulation
from mani_skill.utils.structs.pose import Pose

from tasks.perturbations.sampling import EpisodePerturbation
from tasks.perturbations.scene import ScenePerturbation, registered_env_id

CAMERA_NAMES: tuple[str, ...] = ("front", "left_shoulder", "right_shoulder", "overhead", "wrist")
DEFAULT_CAMERA_SIZE = 128

# World-frame camera placements (table top z = 0, robot base at x = -0.615 facing +x), like RLBench's rig.
_STATIC_CAMERAS: dict[str, tuple[list[float], list[float]]] = {
    "front": ([0.85, 0.0, 0.62], [0.0, 0.0, 0.12]),
    "left_shoulder": ([-0.45, 0.45, 0.95], [0.10, 0.0, 0.05]),
    "right_shoulder": ([-0.45, -0.45, 0.95], [0.10, 0.0, 0.05]),
    "overhead": ([0.02, 0.0, 1.15], [0.06, 0.0, 0.0]),
}
_CAMERA_FOV = np.deg2rad(58.0)

# Button geometry (metres). Pressed means the cap moved down more than 3 mm, as in MemoryBench.
BUTTON_BASE_HALF = (0.045, 0.045, 0.012)
BUTTON_CAP_RADIUS = 0.026
BUTTON_CAP_HALF_HEIGHT = 0.012
BUTTON_TRAVEL = 0.015
BUTTON_PRESS_DEPTH = 0.003
# Where the button is re-sampled every episode (x range, y range), clear of every task's other objects.
BUTTON_REGION = ((-0.12, 0.10), (-0.34, -0.24))


_VARIATION_STREAM = 0x7A1A  # keys the variation draw of an unforced reset apart from other seed-keyed draws


def balanced_variation(seed: int, num_variations: int) -> int:
    """The variation ``tasks.generate`` and ``eval`` give episode ``seed`` by default: they cycle, so any run of
    consecutive seeds covers the variations evenly (10 of each of 3 in 30 seeds)."""
    return int(seed) % int(num_variations)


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


class MemoryBenchEnv(BaseEnv):
    """Base class of the MemoryBench tasks (Panda, table, cameras, button, variations, latched subgoals).

    Subclasses set ``NUM_VARIATIONS``, ``INSTRUCTION``, ``SUBGOALS`` (latched flag names, in task order) and
    ``ORDERED_SUBGOALS``, and implement ``_load_task_objects``, ``_initialize_task`` and ``_subgoal_conditions``.
    They build each object named in their Colosseum config at ``self.object_scale(name)``.

    ``perturbation=`` (one Colosseum factor name or a list, see :mod:`tasks.perturbations`) perturbs every
    episode with draws keyed by the episode seed; ``perturbation_config=`` replaces the task's
    ``configs/colosseum/<task>.yaml``.
    """

    SUPPORTED_ROBOTS = ["panda"]
    SUPPORTED_REWARD_MODES = ("sparse", "none")
    agent: Panda

    NUM_VARIATIONS: ClassVar[int]
    INSTRUCTION: ClassVar[str]
    SUBGOALS: ClassVar[tuple[str, ...]]
    ORDERED_SUBGOALS: ClassVar[bool] = False

    def __init__(self, *args: Any, robot_uids: str = "panda", robot_init_qpos_noise: float = 0.0,
                 perturbation: str | Sequence[str] | None = None, perturbation_config: str | None = None,
                 **kwargs: Any):
        self.robot_init_qpos_noise = robot_init_qpos_noise
        self._perturbation = ScenePerturbation.for_env(registered_env_id(type(self)), perturbation, perturbation_config)
        self._requested_reconfiguration_freq = kwargs.get("reconfiguration_freq")
        self._reconfigure_at_next_reset = False
        super().__init__(*args, robot_uids=robot_uids, **self._perturbation.check_env_kwargs(kwargs))

    # ------------------------------------------------------------------ public task facts
    @property
    def num_variations(self) -> int:
        return self.NUM_VARIATIONS

    @property
    def instruction(self) -> str:
        """The standardized language instruction; it never names the answer."""
        return self.INSTRUCTION

    @property
    def variation(self) -> torch.Tensor:
        """(num_envs,) long: the variation of the current episode."""
        return self._variation

    # ------------------------------------------------------------------ perturbations (tasks.perturbations)
    @property
    def perturbation(self) -> tuple[str, ...]:
        """The active Colosseum factors, () for the baseline."""
        return self._perturbation.factors

    @property
    def perturbation_draw(self) -> EpisodePerturbation:
        """What the active factors drew for the current episode."""
        return self._perturbation.draw(self)

    def set_perturbation(self, perturbation: str | Sequence[str] | None, perturbation_config: str | None = None):
        """Switch factors without making a new env; the next reset rebuilds the scene with them."""
        new = ScenePerturbation.for_env(self._perturbation.env_id, perturbation, perturbation_config)
        new.check_env_kwargs(dict(num_envs=self.num_envs, reconfiguration_freq=self._requested_reconfiguration_freq))
        self._perturbation = new
        self.reconfiguration_freq = 1 if new.rebuilds_scene else (self._requested_reconfiguration_freq or 0)
        self._reconfigure_at_next_reset = True

    def object_scale(self, name: str) -> float:
        """Scale of scene object ``name`` this episode (``mo_size`` / ``ro_size``; 1.0 otherwise)."""
        return self._perturbation.object_scale(self, name)

    def reset(self, seed=None, options=None):
        self._perturbation.note_reset(seed)
        if self._reconfigure_at_next_reset:
            options = dict(options or {}, reconfigure=True)
            self._reconfigure_at_next_reset = False
        return super().reset(seed=seed, options=options)

    # ------------------------------------------------------------------ sensors
    @property
    def _default_sensor_configs(self) -> list[CameraConfig]:
        configs = [
            CameraConfig(uid, sapien_utils.look_at(eye, target), DEFAULT_CAMERA_SIZE, DEFAULT_CAMERA_SIZE,
                         _CAMERA_FOV, 0.01, 3.0)
            for uid, (eye, target) in _STATIC_CAMERAS.items()
        ]
        # Wrist camera on the hand: beside the fingers, looking along the approach (hand +z) axis.
        wrist_pose = sapien_utils.look_at(eye=[0.07, 0.0, 0.0], target=[0.0, 0.0, 0.2], up=[1.0, 0.0, 0.0])
        configs.append(CameraConfig("wrist", wrist_pose, DEFAULT_CAMERA_SIZE, DEFAULT_CAMERA_SIZE,
                                    np.deg2rad(75.0), 0.01, 3.0, mount=self.agent.robot.links_map["panda_hand"]))
        return configs

    @property
    def _default_human_render_camera_configs(self) -> CameraConfig:
        return CameraConfig("render_camera", sapien_utils.look_at([0.75, -0.55, 0.75], [0.0, 0.0, 0.1]),
                            512, 512, 1.0, 0.01, 5.0)

    # ------------------------------------------------------------------ scene
    def _load_agent(self, options: dict) -> None:
        super()._load_agent(options, sapien.Pose(p=[-0.615, 0, 0]))

    def _load_scene(self, options: dict) -> None:
        self.table_scene = TableSceneBuilder(self, robot_init_qpos_noise=self.robot_init_qpos_noise)
        self.table_scene.build()
        self.button = build_button(self.scene, scale=self.object_scale("button"))
        self._load_task_objects(options)
        self._perturbation.load_scene(self)

    def _load_task_objects(self, options: dict) -> None:
        raise NotImplementedError

    # ------------------------------------------------------------------ episodes
    def _initialize_episode(self, env_idx: torch.Tensor, options: dict) -> None:
        b = len(env_idx)
        if not hasattr(self, "_variation"):
            self._variation = torch.zeros(self.num_envs, dtype=torch.long, device=self.device)
            self._latched = torch.zeros(self.num_envs, len(self.SUBGOALS), dtype=torch.bool, device=self.device)
        self._variation[env_idx] = self._choose_variation(env_idx, options)
        self._latched[env_idx] = False
        self.table_scene.initialize(env_idx)

        rng = self._batched_episode_rng[env_idx]
        bx = rng.uniform(*BUTTON_REGION[0])
        by = rng.uniform(*BUTTON_REGION[1])
        button_xyz = torch.zeros(b, 3, device=self.device)
        button_xyz[:, 0] = torch.as_tensor(bx, dtype=torch.float32, device=self.device).reshape(b)
        button_xyz[:, 1] = torch.as_tensor(by, dtype=torch.float32, device=self.device).reshape(b)
        self.button.set_root_pose(Pose.create_from_pq(button_xyz))
        self.button.set_qpos(torch.zeros(b, 1, device=self.device))
        self.button.set_qvel(torch.zeros(b, 1, device=self.device))
        self._initialize_task(env_idx, options)
        self._perturbation.initialize_episode(self)

    def _choose_variation(self, env_idx: torch.Tensor, options: dict) -> torch.Tensor:
        # Always take one draw from the episode RNG, so the rest of the scene for a seed is the same whichever way
        # the variation is chosen. The variation itself comes from a generator keyed by the seed: the first draws
        # of RandomState(seed) are correlated across consecutive seeds (1,000,000-1,000,009 drew the same
        # ReopenDrawer variation nine times).
        self._batched_episode_rng[env_idx].randint(0, self.NUM_VARIATIONS)
        requested = (options or {}).get("variation")
        if requested is None:
            seeds = np.asarray(self._episode_seed).reshape(-1)[np.asarray(torch.as_tensor(env_idx).cpu()).reshape(-1)]
            drawn = [np.random.default_rng([int(s) % 2**63, _VARIATION_STREAM]).integers(self.NUM_VARIATIONS)
                     for s in seeds]
            return torch.as_tensor(np.asarray(drawn).reshape(len(env_idx)), dtype=torch.long, device=self.device)
        array = np.asarray(requested).reshape(-1)
        if array.dtype.kind not in "iu" or array.size == 0 or array.min() < 0 or array.max() >= self.NUM_VARIATIONS:
            raise ValueError(
                f"variation {requested!r} out of range for {type(self).__name__}: "
                f"allowed integers 0..{self.NUM_VARIATIONS - 1}"
            )
        values = torch.as_tensor(array, dtype=torch.long, device=self.device)
        if len(values) == 1:
            values = values.expand(len(env_idx))
        if len(values) != len(env_idx):
            raise ValueError(f"got {len(values)} variations for {len(env_idx)} environments being reset")
        return values.clone()

    def _initialize_task(self, env_idx: torch.Tensor, options: dict) -> None:
        raise NotImplementedError

    def variation_anchors(self) -> torch.Tensor:
        """(num_envs, NUM_VARIATIONS, 3) world point of what must be remembered, for each variation.

        After the cue, a goal that depends on the variation moves with it: the goal ``p`` of variation ``v`` is
        ``p + anchors[j] - anchors[v]`` in variation ``j``. Open-loop evaluation scores a memory decision by which
        of these versions a prediction lies nearest."""
        raise NotImplementedError

    # ------------------------------------------------------------------ success
    def button_pressed_now(self) -> torch.Tensor:
        """(num_envs,) bool: the cap is pushed down more than 3 mm."""
        return self.button.get_qpos()[:, 0] < -BUTTON_PRESS_DEPTH

    def _subgoal_conditions(self) -> dict[str, torch.Tensor]:
        """Each subgoal's condition at this instant, (num_envs,) bool, keyed by the names in ``SUBGOALS``."""
        raise NotImplementedError

    def _task_success(self, latched: dict[str, torch.Tensor]) -> torch.Tensor:
        """Success from the latched flags; subclasses add non-latched end conditions."""
        return torch.stack(list(latched.values()), dim=1).all(dim=1)

    def _after_simulation_step(self) -> None:
        conditions = self._subgoal_conditions()
        for i, name in enumerate(self.SUBGOALS):
            now = conditions[name]
            if self.ORDERED_SUBGOALS and i > 0:
                now = now & self._latched[:, i - 1]
            self._latched[:, i] |= now

    def latched_subgoals(self) -> dict[str, torch.Tensor]:
        return {name: self._latched[:, i].clone() for i, name in enumerate(self.SUBGOALS)}

    def evaluate(self) -> dict[str, torch.Tensor]:
        latched = self.latched_subgoals()
        return dict(**latched, success=self._task_success(latched), variation=self._variation.clone())

    def _get_obs_extra(self, info: dict) -> dict[str, torch.Tensor]:
        return dict(tcp_pose=self.agent.tcp_pose.raw_pose)

    # ------------------------------------------------------------------ state (non-sim task state included)
    def get_state_dict(self) -> dict:
        state = super().get_state_dict()
        state["task"] = dict(variation=self._variation.clone(), latched=self._latched.clone())
        return state

    def set_state_dict(self, state: dict, env_idx: torch.Tensor | None = None) -> None:
        state = dict(state)
        task = state.pop("task", None)
        super().set_state_dict(state, env_idx)
        if task is not None:
            idx = slice(None) if env_idx is None else env_idx
            self._variation[idx] = torch.as_tensor(task["variation"], device=self.device).long()
            self._latched[idx] = torch.as_tensor(task["latched"], device=self.device).bool()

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
