"""The measurements of ``python -m benchmarks.env_steps``: env steps/s (state-only and with every camera) and
demos/minute of one task, in this process (one CPU worker), and their Markdown table."""
from __future__ import annotations

import tempfile
import time

import gymnasium as gym
import numpy as np

import tasks.envs  # noqa: F401  (registers the task pack)
from tasks.generation.config import GenerateConfig
from tasks.generation.episode import EpisodeGenerator
from tasks.solvers.registry import get_demonstrator


def _steps_per_second(env: gym.Env, steps: int) -> float:
    """Steps/s of ``steps`` pd_joint_pos steps of a slow sinusoidal arm motion from the rest pose of seed 0."""
    env.reset(seed=0)
    robot = env.unwrapped.agent.robot
    rest = robot.get_qpos()[0, :7].cpu().numpy()
    dt = env.unwrapped.control_timestep
    start = time.perf_counter()
    for i in range(steps):
        target = rest + 0.3 * np.sin(2 * np.pi * 0.25 * i * dt) * np.array([1, 0.5, 0, 0.5, 0, 0.5, 1])
        env.step(np.hstack([target, 1.0]))
    return steps / (time.perf_counter() - start)


def bench_task(task: str, steps: int, render_steps: int, episodes: int, image_size: int | None) -> dict:
    """One table row of ``task``: state-only and camera steps/s, and demos/minute of the demonstrator alone and of
    the whole ``tasks.generate`` pipeline over seeds ``0 .. episodes - 1``. ``image_size`` None: the task's."""
    row: dict = {"task": task}
    env = gym.make(task, obs_mode="state", render_backend="none", control_mode="pd_joint_pos")
    row["state_steps_per_s"] = _steps_per_second(env, steps)
    env.close()

    sensor_configs = {} if image_size is None else {"sensor_configs": dict(width=image_size, height=image_size)}
    env = gym.make(task, obs_mode="rgb+depth", render_backend="cpu", control_mode="pd_joint_pos", **sensor_configs)
    row["cameras"] = len(env.unwrapped._sensors)
    row["image_size"] = next(iter(env.unwrapped._sensors.values())).config.width
    row["camera_steps_per_s"] = _steps_per_second(env, render_steps)
    env.close()

    with tempfile.TemporaryDirectory() as out:
        generator = EpisodeGenerator(GenerateConfig(task=task, episodes=episodes, out=out, image_size=image_size))
        demonstrator = get_demonstrator(task)
        start = time.perf_counter()
        solved = [demonstrator(generator.recorder, seed, None) for seed in range(episodes)]
        row["demonstrator_demos_per_min"] = 60 * episodes / (time.perf_counter() - start)
        generator.renderer  # built outside the timed loop, like a worker that has been running for a while
        start = time.perf_counter()
        rows = [generator.run(seed) for seed in range(episodes)]
        row["pipeline_demos_per_min"] = 60 * episodes / (time.perf_counter() - start)
    succeeded = [r for r in rows if r["status"] == "succeeded"]
    row["solved"] = f"{sum(solved)}/{episodes}"
    row["steps_mean"] = np.mean([r["num_steps"] for r in succeeded]) if succeeded else float("nan")
    row["keyframes_mean"] = np.mean([r["num_keyframes"] for r in succeeded]) if succeeded else float("nan")
    return row


def markdown(rows: list[dict]) -> str:
    lines = [
        "| task | state-only steps/s | cameras | camera steps/s | demo steps | keyframes | solved "
        "| demos/min (demonstrator) | demos/min (pipeline) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['task']} | {r['state_steps_per_s']:.0f} | {r['cameras']} x {r['image_size']}² "
            f"| {r['camera_steps_per_s']:.1f} | {r['steps_mean']:.0f} | {r['keyframes_mean']:.1f} | {r['solved']} "
            f"| {r['demonstrator_demos_per_min']:.1f} | {r['pipeline_demos_per_min']:.1f} |"
        )
    return "\n".join(lines)
