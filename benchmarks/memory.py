"""SAM2Act+ ``predict`` latency against SAM2Act with a full memory bank (target: <= 15% overhead at paper scale).

    python -m benchmarks.memory --scale cpu paper --repeats 10 [--device cuda] [--json out.json]

Both models share one network (SAM2Act+ wraps the SAM2Act policy), so the difference is the memory alone: memory
attention over ``num_maskmem`` memories per view plus the memory encoder. The bank is filled first and stays full
(FIFO). The two are timed alternately, call by call, so that load on a shared machine hits both alike; the headline
is the fastest call of each (least disturbed by other load), medians in brackets. "memory alone" times the memory
modules by themselves (attention over the full bank + encoding one memory), as a share of SAM2Act's predict. Observations are analytic tabletop scenes in ManiSkill's rgb+depth format (4 cameras, 128^2).
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path
from typing import Callable

import torch

from tests.synthetic_scenes import tabletop_observation
from sam2act_ms.utils.io import write_json_atomic

from sam2act_ms.models.sam2act_plus import SAM2ActPlus, build_sam2act_plus, load_plus_config

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "model"
SCALES = {"paper": CONFIGS / "sam2act_plus.yaml", "cpu": CONFIGS / "sam2act_plus_cpu.yaml"}
INSTRUCTION = "open the drawer you closed before"


def _timed(fn: Callable[[], object], device: torch.device) -> float:
    if device.type == "cuda":
        torch.cuda.synchronize(device)
    start = time.perf_counter()
    fn()
    if device.type == "cuda":
        torch.cuda.synchronize(device)
    return time.perf_counter() - start


def bench_scale(scale: str, device: torch.device, batch: int, repeats: int, camera_size: int) -> dict[str, float]:
    """-> median latencies (ms) of SAM2Act and SAM2Act+ predict with a full bank, and the overhead (%)."""
    torch.manual_seed(0)
    plus: SAM2ActPlus = build_sam2act_plus(load_plus_config(SCALES[scale])).to(device).eval()
    policy = plus.policy
    obs = tabletop_observation(batch=batch, size=camera_size, cameras=policy.cfg.render.cameras)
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


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scale", nargs="+", choices=sorted(SCALES), default=["cpu", "paper"])
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--batch", type=int, default=1, help="environments stepped together")
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--camera-size", type=int, default=128)
    parser.add_argument("--json", type=Path, default=None, help="also write the results here")
    args = parser.parse_args(argv)
    device = torch.device(args.device)
    results = {}
    print(f"device {device} ({torch.cuda.get_device_name(device) if device.type == 'cuda' else 'cpu'}, "
          f"{torch.get_num_threads()} threads), batch {args.batch}, {args.repeats} alternating calls; "
          "fastest call (median in brackets)")
    print(f"{'scale':<6} {'SAM2Act ms':>18} {'SAM2Act+ ms':>18} {'overhead':>9} {'memory alone':>18}  memory params")
    for scale in args.scale:
        r = bench_scale(scale, device, args.batch, args.repeats, args.camera_size)
        results[scale] = r
        print(f"{scale:<6} {r['sam2act_ms']:>8.1f} ({r['sam2act_median_ms']:>7.1f}) "
              f"{r['sam2act_plus_ms']:>8.1f} ({r['sam2act_plus_median_ms']:>7.1f}) {r['overhead_pct']:>8.1f}% "
              f"{r['memory_modules_ms']:>8.1f} ({r['memory_modules_pct']:>4.1f}%)  "
              f"{r['memory_params_M']:.2f}M over {r['policy_params_M']:.1f}M, {r['num_maskmem']} memories/view")
    if args.json is not None:
        write_json_atomic(args.json, {"device": str(device), "batch": args.batch, "repeats": args.repeats,
                                      "results": results})


if __name__ == "__main__":
    main()
