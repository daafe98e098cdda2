"""The scene every task of the pack shares: a Panda on the table, five RLBench-style cameras, the Colosseum
perturbation hooks, the episode's variation and latched subgoal flags polled at every physics step.

A task family subclasses :class:`TabletopTaskEnv` (MemoryBench: :class:`tasks.memorybench.base.MemoryBenchEnv`,
The Colosseum: :class:`tasks.colosseum.base.ColosseumEnv`); each task file then reads top to bottom:
``_load_task_objects`` builds its objects, ``_initialize_task`` places them for the episode's variation and
``evaluate`` (or ``_subgoal_conditions`` / ``_task_success``) says when it is solved.
"""
from __future__ import annotations

from typing import Any, ClassVar, Sequence

import numpy as np
import sapien
import torch

from mani_skill.agents.robots import Panda
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils import sapien_utils
from mani_skill.utils.scene_builder.table import TableSceneBuilder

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

_VARIATION_STREAM = 0x7A1A  # keys the variation draw of an unforced reset apart from other seed-keyed draws


def balanced_variation(seed: int, num_variations: int) -> int:
    """The variation ``tasks.generate`` and ``eval`` give episode ``seed`` by default: they cycle, so any run of
    consecutive seeds covers the variations evenly (10 of each of 3 in 30 seeds)."""
    return int(seed) % int(num_variations)


class TabletopTaskEnv(BaseEnv):
    """Panda, table, cameras, Colosseum perturbations, variations and latched subgoals.

    Subclasses set ``NUM_VARIATIONS`` and ``INSTRUCTION``, optionally ``SUBGOALS`` (latched flag names, in task
    order) with ``ORDERED_SUBGOALS``, and implement ``_load_task_objects`` and ``_initialize_task``. They build
    each object named in their Colosseum config at ``self.object_scale(name)``. A task family adds objects every
    task of it has with ``_load_fixtures`` / ``_initialize_fixtures`` (built before, and placed before, the
    task's own) and per-episode task state with ``_reset_task_state``.

    ``perturbation=`` (one Colosseum factor name or a list, see :mod:`tasks.perturbations`) perturbs every
    episode with draws keyed by the episode seed; ``perturbation_config=`` replaces the task's
    ``configs/colosseum/<task>.yaml``.
    """

    SUPPORTED_ROBOTS = ["panda"]
    SUPPORTED_REWARD_MODES = ("sparse", "none")
    agent: Panda

    NUM_VARIATIONS: ClassVar[int]
    INSTRUCTION: ClassVar[str]
    SUBGOALS: ClassVar[tuple[str, ...]] = ()
    ORDERED_SUBGOALS: ClassVar[bool] = False
    # The scripted arm (tasks.planner.ScriptedArm) ends every motion in the goal pose's canonical configuration,
    # so the joints at a keyframe do not depend on the path the arm came by (MemoryBench: the path is the variation).
    PATH_INDEPENDENT_ARM: ClassVar[bool] = False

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
        """The standardized language instruction of the current episode."""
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
        self._load_fixtures(options)
        self._load_task_objects(options)
        self._perturbation.load_scene(self)

    def _load_fixtures(self, options: dict) -> None:
        """Objects every task of the family has (built before the task's own); none by default."""

    def _load_task_objects(self, options: dict) -> None:
        raise NotImplementedError

    # ------------------------------------------------------------------ episodes
    def _initialize_episode(self, env_idx: torch.Tensor, options: dict) -> None:
        if not hasattr(self, "_variation"):
            self._variation = torch.zeros(self.num_envs, dtype=torch.long, device=self.device)
            self._latched = torch.zeros(self.num_envs, len(self.SUBGOALS), dtype=torch.bool, device=self.device)
        self._variation[env_idx] = self._choose_variation(env_idx, options)
        self._latched[env_idx] = False
        self.table_scene.initialize(env_idx)
        self._initialize_fixtures(env_idx)
        self._initialize_task(env_idx, options)
        self._perturbation.initialize_episode(self)

    def _initialize_fixtures(self, env_idx: torch.Tensor) -> None:
        """Place the family's fixtures (before the task's own objects); nothing by default."""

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

    # ------------------------------------------------------------------ success
    def _subgoal_conditions(self) -> dict[str, torch.Tensor]:
        """Each subgoal's condition at this instant, (num_envs,) bool, keyed by the names in ``SUBGOALS``."""
        return {}

    def _task_success(self, latched: dict[str, torch.Tensor]) -> torch.Tensor:
        """Success from the latched flags; subclasses add non-latched end conditions."""
        return torch.stack(list(latched.values()), dim=1).all(dim=1)

    def _after_simulation_step(self) -> None:
        if not self.SUBGOALS:
            return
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
