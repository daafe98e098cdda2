"""The measurements of ``python -m benchmarks.models``: a SAM2Act policy's ``predict_keyframe`` latency at batch 1
and its training-step time (forward + loss + backward + AdamW step), on synthetic full-size inputs."""
from __future__ import annotations

import resource
import statistics
import time

import torch

from sam2act_ms.geometry import fuse_cameras
from sam2act_ms.models.config import load_model_config
from sam2act_ms.models.policy import build_policy, parameter_counts
from tests.synthetic_scenes import TabletopScene, tabletop_observation

INSTRUCTION = "push the button, then put the block back"


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _time(fn, device: torch.device, warmup: int, repeats: int) -> tuple[float, float]:
    """-> median wall seconds, median process CPU seconds of ``fn``."""
    for _ in range(warmup):
        fn()
    wall, cpu = [], []
    for _ in range(repeats):
        _sync(device)
        start, start_cpu = time.perf_counter(), time.process_time()
        fn()
        _sync(device)
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return statistics.median(wall), statistics.median(cpu)


def _observation(batch: int, cameras: tuple[str, ...]) -> dict:
    obs = tabletop_observation(batch=batch, size=128, cameras=cameras)
    obs["agent"] = {"qpos": torch.tensor([[0.0] * 7 + [0.04, 0.04]]).expand(batch, -1).clone()}
    return obs


def _training_batch(policy, batch: int, device: torch.device) -> dict[str, torch.Tensor]:
    obs = _observation(batch, policy.cfg.render.cameras)
    points, rgb, valid = fuse_cameras(obs, policy.cfg.render.cameras)
    lang_tokens, lang_mask = policy.instructions([INSTRUCTION] * batch)
    scene = TabletopScene()
    target = torch.tensor(scene.sphere_center) + torch.tensor([0.0, 0.0, scene.sphere_radius])
    return {k: v.to(device) for k, v in {
        "points": points, "rgb": rgb, "valid": valid,
        "proprio": torch.tensor([[1.0, 0.04, 0.04, 1.0]]).expand(batch, -1),
        "lang_tokens": lang_tokens, "lang_mask": lang_mask,
        "target_pos": target.expand(batch, -1), "target_quat": torch.tensor([[0.0, 1.0, 0.0, 0.0]]).expand(batch, -1),
        "gripper_open": torch.ones(batch, dtype=torch.long), "ignore_collision": torch.zeros(batch, dtype=torch.long),
    }.items()}


def _fitting_micro_batch(step_at_one, batch: int) -> int:
    """Run one step at micro-batch 1 (the warm-up) and return the largest micro-batch whose activations fit in 70%
    of the available RAM, judged from the process's peak memory over its memory before (the paper config needs about
    4 GB per sample on CPU, so a batch of 8 does not fit a 24 GB machine at once)."""
    before = _current_rss_bytes()
    step_at_one()
    per_sample = max(_peak_rss_bytes() - before, 1)
    return max(1, min(batch, int(0.7 * _available_bytes() / per_sample)))


def _peak_rss_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux reports KiB


def _current_rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize()


def _available_bytes() -> int:
    with open("/proc/meminfo") as f:
        for line in f:
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    raise RuntimeError("MemAvailable missing from /proc/meminfo")


def bench_config(path: str, device: torch.device, repeats: int, train_batch: int) -> dict[str, float]:
    """-> parameter counts (millions), the median ``predict_keyframe`` time at batch 1 and training-step time at
    ``train_batch`` (wall and process CPU ms) of the model YAML ``path``, and the micro-batch the step used."""
    torch.manual_seed(0)
    cfg = load_model_config(path)
    policy = build_policy(cfg).to(device)
    counts = parameter_counts(policy)

    obs = _observation(1, cfg.render.cameras)
    obs = {"sensor_data": {c: {k: v.to(device) for k, v in d.items()} for c, d in obs["sensor_data"].items()},
           "sensor_param": {c: {k: v.to(device) for k, v in d.items()} for c, d in obs["sensor_param"].items()},
           "agent": {"qpos": obs["agent"]["qpos"].to(device)}}
    policy.reset()
    predict = _time(lambda: policy.predict_keyframe(obs, INSTRUCTION), device, warmup=1, repeats=repeats)

    batch = _training_batch(policy, train_batch, device)
    policy.train()
    opt = torch.optim.AdamW([p for p in policy.parameters() if p.requires_grad], lr=1e-4)

    def step(micro_batch: int) -> None:
        """One optimizer step on the whole batch, its gradient accumulated over chunks of ``micro_batch``."""
        opt.zero_grad(set_to_none=True)
        for start in range(0, train_batch, micro_batch):
            chunk = {k: v[start:start + micro_batch] for k, v in batch.items()}
            loss, _ = policy.compute_loss(chunk)
            (loss * (len(chunk["points"]) / train_batch)).backward()
        opt.step()

    micro_batch = _fitting_micro_batch(lambda: step(1), train_batch) if device.type == "cpu" else train_batch
    # on CPU the micro-batch probe above was the warm-up
    train = _time(lambda: step(micro_batch), device, warmup=0 if device.type == "cpu" else 1, repeats=repeats)
    return {"micro_batch": micro_batch, "params_M": counts["total"] / 1e6, "trainable_M": counts["trainable"] / 1e6,
            "predict_ms": 1e3 * predict[0], "predict_cpu_ms": 1e3 * predict[1],
            "train_step_ms": 1e3 * train[0], "train_step_cpu_ms": 1e3 * train[1]}
