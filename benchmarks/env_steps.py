"""Throughput of the task pack: env steps/s (state-only and with every camera) and demos/minute.

    python -m benchmarks.env_steps [--tasks ID ...] [--steps 300] [--render-steps 30] [--demos 3] [--image-size PX]

Measures, per task, in this process (one CPU worker):

* state-only steps/s: obs_mode 'state', no renderer, pd_joint_pos, a slow sinusoidal arm motion;
* camera steps/s: obs_mode 'rgb+depth' with every camera of the task rendered on the CPU each step;
* demos/minute of the demonstrator alone (state-only), and of the whole ``tasks.generate`` pipeline
  (demonstrator, keyframes, rendering every 10th state and the keyframes, writing the episode).

Prints a Markdown table. Without arguments it runs the MemoryBench tasks, or PickCube-v1 while they are
not registered. Numbers depend on the machine and its load; nothing here asserts a speed.
"""
from __future__ import annotations

import argparse
import tempfile
import time

import gymnasium as gym
import numpy as np

import tasks  # noqa: F401  (registers the task pack)
from tasks.solvers.registry import get_demonstrator
from tasks.generate import EpisodeGenerator, GenerateConfig

FALLBACK_TASK = "PickCube-v1"


def default_tasks() -> list[str]:
    from mani_skill.utils.registration import REGISTERED_ENVS

    registered = [t for t in tasks.MEMORYBENCH_TASKS if t in REGISTERED_ENVS]
    return registered or [FALLBACK_TASK]


def _steps_per_second(env: gym.Env, steps: int) -> float:
    env.reset(seed=0)
    robot = env.unwrapped.agent.robot
    rest = robot.get_qpos()[0, :7].cpu().numpy()
    dt = env.unwrapped.control_timestep
    start = time.perf_counter()
    for i in range(steps):
        target = rest + 0.3 * np.sin(2 * np.pi * 0.25 * i * dt) * np.array([1, 0.5, 0, 0.5, 0, 0.5, 1])
        env.step(np.hstack([target, 1.0]))
    return steps / (time.perf_counter() - start)


def bench_task(task: str, steps: int, render_steps: int, demos: int, image_size: int | None) -> dict:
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
        generator = EpisodeGenerator(GenerateConfig(task=task, episodes=demos, out=out, image_size=image_size))
        demonstrator = get_demonstrator(task)
        start = time.perf_counter()
        solved = [demonstrator(generator.recorder, seed, None) for seed in range(demos)]
        row["demonstrator_demos_per_min"] = 60 * demos / (time.perf_counter() - start)
        generator.renderer  # built outside the timed loop, like a worker that has been running for a while
        start = time.perf_counter()
        rows = [generator.run(seed) for seed in range(demos)]
        row["pipeline_demos_per_min"] = 60 * demos / (time.perf_counter() - start)
    succeeded = [r for r in rows if r["status"] == "succeeded"]
    row["solved"] = f"{sum(solved)}/{demos}"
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


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.env_steps", description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", nargs="+", default=None, help="env ids (default: the MemoryBench tasks)")
    parser.add_argument("--steps", type=int, default=300, help="state-only steps timed")
    parser.add_argument("--render-steps", type=int, default=30, help="camera steps timed")
    parser.add_argument("--demos", type=int, default=3, help="demos timed per task")
    parser.add_argument("--image-size", type=int, default=None, help="camera resolution (default: the task's)")
    args = parser.parse_args(argv)
    for name in ("steps", "render_steps", "demos"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    rows = [bench_task(t, args.steps, args.render_steps, args.demos, args.image_size) for t in args.tasks or default_tasks()]
    print(markdown(rows))


if __name__ == "__main__":
    main()
