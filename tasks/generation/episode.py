"""One seed of one task -> a committed episode (``<out>/<task>/episodes/seed_<seed>.{h5,json}``, format:
:mod:`sam2act_ms.data.episode_file`) or a failure record.

The task's demonstrator runs in a state-only env wrapped in a :class:`DemoRecorder`; the keyframes are found in the
dense record; every ``obs_every``-th state and every keyframe is rendered again in a second env with cameras.
"""
from __future__ import annotations

import random
import sys
import time
import traceback
from typing import Any

import gymnasium as gym
import numpy as np

from sam2act_ms.data.episode import Episode, Keyframes
from sam2act_ms.data.episode_file import episode_paths, write_episode, write_failure
from sam2act_ms.data.mcap_episode import write_episode_mcap
from tasks.base import balanced_variation
from tasks.generation.config import GenerateConfig
from tasks.generation.version import demonstrator_version
from tasks.recording.recorder import DemoRecorder
from tasks.recording.render import ObservationRenderer
from tasks.solvers.registry import get_demonstrator


class EpisodeGenerator:
    """Runs seeds of one task; builds its two envs (recording and rendering) on first use."""

    def __init__(self, config: GenerateConfig):
        self.config = config
        self.task_dir = config.task_dir
        self._recorder: DemoRecorder | None = None
        self._renderer: ObservationRenderer | None = None
        self.version = demonstrator_version(config.task, config.perturbation is not None)

    @property
    def recorder(self) -> DemoRecorder:
        """The state-only recording env (a DemoRecorder), built on first use."""
        if self._recorder is None:
            self._recorder = DemoRecorder(
                gym.make(self.config.task, obs_mode="state_dict", render_backend="none", control_mode="pd_joint_pos",
                         **self.config.env_kwargs())
            )
        return self._recorder

    @property
    def renderer(self) -> ObservationRenderer:
        """The camera env (an ObservationRenderer), built on first use."""
        if self._renderer is None:
            self._renderer = ObservationRenderer(self.config.task, image_size=self.config.image_size,
                                                 **self.config.env_kwargs())
        return self._renderer

    def run(self, seed: int) -> dict[str, Any]:
        """Generate, label, render and commit the episode of ``seed``. Returns a summary row."""
        recorder = self.recorder
        start = time.perf_counter()
        random.seed(seed)
        np.random.seed(seed % 2**32)  # helpers such as trimesh point sampling use the global RNG
        demonstrator = get_demonstrator(self.config.task)
        recorder.clear()
        base = recorder.unwrapped
        variation = self.config.variation
        if variation is None and hasattr(base, "num_variations"):
            variation = balanced_variation(seed, base.num_variations)
        try:
            solved = bool(demonstrator(recorder, seed, variation))
            reason = "" if solved else recorder.failure_reason()
        except Exception as e:  # a crash on one seed is that seed's failure, reported, not the run's end
            solved, reason = False, f"demonstrator raised {type(e).__name__}: {e}"
            print(f"[tasks.generate] seed {seed}: {reason}\n{traceback.format_exc()}", file=sys.stderr)
        traj = recorder.trajectory() if recorder.has_record else None
        if solved and traj is not None and "success" in traj.info and not bool(traj.info["success"][-1]):
            solved, reason = False, "demonstrator returned True but the env's final success flag is False"
        if solved and traj is not None and traj.num_steps == 0:
            solved, reason = False, "demonstrator took no steps"
        if traj is not None and "variation" in traj.info:
            variation = int(traj.info["variation"][-1])
        meta = {"variation": variation, "instruction": getattr(base, "instruction", None),
                "demonstrator_version": self.version}
        if hasattr(base, "variation_anchors"):
            meta["variation_anchors"] = base.variation_anchors()[0].cpu().numpy().round(5).tolist()
        if not solved:
            write_failure(self.task_dir, seed, reason, {**meta, "num_steps": traj.num_steps if traj else 0,
                                                        "generation_seconds": round(time.perf_counter() - start, 3)})
            return {"seed": seed, "status": "failed", "reason": reason, "seconds": time.perf_counter() - start}

        keyframes = Keyframes.from_trajectory(traj)
        frames = np.union1d(np.arange(0, traj.num_steps + 1, self.config.obs_every), keyframes.index)
        observations = self.renderer.render(traj, frames)
        meta.update(
            obs_every=self.config.obs_every,
            cameras=self.renderer.camera_names,
            image_size=self.config.image_size,
            joint_names=[j.get_name() for j in base.agent.robot.get_active_joints()],
            render_env_kwargs=self.renderer.env_kwargs,
            generation_seconds=round(time.perf_counter() - start, 3),
        )
        episode = Episode(traj, keyframes, frames, observations, True, meta)
        spec = recorder.spec
        env_info = {
            "env_id": self.config.task,
            "env_kwargs": dict(spec.kwargs) if spec is not None else {},
            "max_episode_steps": spec.max_episode_steps if spec is not None else None,
        }
        if self.config.mcap:  # before the commit record: a committed episode always has its mcap
            write_episode_mcap(episode, episode_paths(self.task_dir, seed)["mcap"])
        write_episode(self.task_dir, episode, env_info)
        return {
            "seed": seed, "status": "succeeded", "num_keyframes": len(keyframes), "num_steps": traj.num_steps,
            "seconds": time.perf_counter() - start,
        }
