"""The measurement of ``python -m benchmarks.memory``: SAM2Act and SAM2Act+ ``predict_keyframe`` latency with a
full memory bank, timed alternately, and the memory modules alone."""
from __future__ import annotations

import statistics
import time
from pathlib import Path
from typing import Callable

import torch

from sam2act_ms.models.sam2act_plus import SAM2ActPlus, build_sam2act_plus, load_plus_config
from tests.synthetic_scenes import tabletop_observation

INSTRUCTION = "open the drawer you closed before"


def _timed(fn: Callable[[], object], device: torch.device) -> float:
    if device.type == "cuda":
        torch.cuda.synchronize(device)
    start = time.perf_counter()
    fn()
    if device.type == "cuda":
        torch.cuda.synchronize(device)
    return time.perf_counter() - start


def bench_scale(model_config: Path, device: torch.device, batch: int, repeats: int,
                image_size: int) -> dict[str, float]:
    """-> the fastest and median latencies (ms) of SAM2Act and SAM2Act+ (``model_config``, a SAM2Act+ YAML)
    predict with a full bank, the overhead (%), the memory modules' own time and the parameter counts."""
    torch.manual_seed(0)
    plus: SAM2ActPlus = build_sam2act_plus(load_plus_config(model_config)).to(device).eval()
    policy = plus.policy
    obs = tabletop_observation(batch=batch, size=image_size, cameras=policy.cfg.render.cameras)
    obs["agent"] = {"qpos": torch.tensor([[0.0, 0.0, 0.0, -2.0, 0.0, 2.0, 0.8, 0.04, 0.04]]).expand(batch, -1)}

    policy.predict_keyframe(obs, INSTRUCTION)  # loads the text encoder, warms up kernels
    plus.reset()
    for _ in range(plus.memory.cfg.num_maskmem):  # fill the bank
        plus.predict_keyframe(obs, INSTRUCTION)
    base_times, plus_times = [], []
    for _ in range(repeats):
        base_times.append(_timed(lambda: policy.predict_keyframe(obs, INSTRUCTION), device))
        plus_times.append(_timed(lambda: plus.predict_keyframe(obs, INSTRUCTION), device))
    assert plus.bank.num_entries(0) == plus.memory.cfg.num_maskmem

    # The memory modules alone on this episode's token map: attention over the full bank + encoding one memory.
    with torch.no_grad():
        coarse = policy.forward_coarse(policy.batch_from_obs(obs, INSTRUCTION, device))
        tokens, logits = coarse.feats.tokens, coarse.heatmap_logits
        memory_times = [_timed(lambda: plus.memory.encode(plus.memory.condition(tokens, plus.bank), logits), device)
                        for _ in range(repeats)]
    base_ms, plus_ms, memory_ms = (1e3 * min(t) for t in (base_times, plus_times, memory_times))
    return {"sam2act_ms": base_ms, "sam2act_plus_ms": plus_ms, "overhead_pct": 100.0 * (plus_ms / base_ms - 1.0),
            "sam2act_median_ms": 1e3 * statistics.median(base_times),
            "sam2act_plus_median_ms": 1e3 * statistics.median(plus_times),
            "memory_modules_ms": memory_ms, "memory_modules_pct": 100.0 * memory_ms / base_ms,
            "num_maskmem": plus.memory.cfg.num_maskmem,
            "memory_params_M": sum(p.numel() for p in plus.memory.parameters()) / 1e6,
            "policy_params_M": sum(p.numel() for p in policy.parameters()) / 1e6}
