"""SAM2Act+ ``predict`` latency against SAM2Act with a full memory bank (target: <= 15% overhead at paper scale).

    python -m benchmarks.memory [scales=cpu,paper] [repeats=10] [device=cuda] [out=memory.json]

Both models share one network (SAM2Act+ wraps the SAM2Act policy), so the difference is the memory alone: memory
attention over ``num_maskmem`` memories per view plus the memory encoder. The bank is filled first and stays full
(FIFO). The two are timed alternately, call by call, so that load on a shared machine hits both alike; the headline
is the fastest call of each (least disturbed by other load), medians in brackets. "memory alone" times the memory
modules by themselves (attention over the full bank + encoding one memory), as a share of SAM2Act's predict.
Observations are analytic tabletop scenes in ManiSkill's rgb+depth format (4 cameras).
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from sam2act_ms.utils.cli import at_least, check_output_file, command_name, input_errors, one_of, parse_command, setting
from sam2act_ms.utils.device import DEVICES
from sam2act_ms.utils.io import write_json_atomic

PROG = "benchmarks.memory"
MODEL_CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "model"
SCALES = {"cpu": MODEL_CONFIGS / "sam2act_plus_cpu.yaml", "paper": MODEL_CONFIGS / "sam2act_plus.yaml"}
"""The SAM2Act+ model YAML of each scale."""


@dataclass
class MemoryBenchConfig:
    scales: list[str] = setting(factory=lambda: ["cpu", "paper"],
                                help="model scales timed: cpu (configs/model/sam2act_plus_cpu.yaml), paper "
                                     "(configs/model/sam2act_plus.yaml)")
    device: str = setting("auto", help="auto (cuda when available, else cpu), cpu or cuda")
    batch: int = setting(1, help="environments stepped together")
    repeats: int = setting(10, help="alternating calls timed per model (fastest and median reported)")
    image_size: int = setting(128, help="camera width = height in pixels")
    out: str | None = setting(None, help="also write the results to this JSON file (null: print only)")

    def check(self) -> None:
        for scale in self.scales:
            one_of("scales", scale, SCALES)
        one_of("device", self.device, DEVICES)
        for name in ("batch", "repeats", "image_size"):
            at_least(name, getattr(self, name), 1)
        if self.out is not None:
            check_output_file(self.out, "out")


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, MemoryBenchConfig, argv)
    import torch

    from sam2act_ms.utils.device import resolve_device

    with input_errors(command_name(PROG)):
        device = resolve_device(config.device)
    from benchmarks.memory_latency import bench_scale

    print(f"device {device} ({torch.cuda.get_device_name(device) if device.type == 'cuda' else 'cpu'}, "
          f"{torch.get_num_threads()} threads), batch {config.batch}, {config.repeats} alternating calls; "
          "fastest call (median in brackets)")
    print(f"{'scale':<6} {'SAM2Act ms':>18} {'SAM2Act+ ms':>18} {'overhead':>9} {'memory alone':>18}  memory params")
    results = {}
    for scale in config.scales:
        r = results[scale] = bench_scale(SCALES[scale], device, config.batch, config.repeats, config.image_size)
        print(f"{scale:<6} {r['sam2act_ms']:>8.1f} ({r['sam2act_median_ms']:>7.1f}) "
              f"{r['sam2act_plus_ms']:>8.1f} ({r['sam2act_plus_median_ms']:>7.1f}) {r['overhead_pct']:>8.1f}% "
              f"{r['memory_modules_ms']:>8.1f} ({r['memory_modules_pct']:>4.1f}%)  "
              f"{r['memory_params_M']:.2f}M over {r['policy_params_M']:.1f}M, {r['num_maskmem']} memories/view")
    if config.out is not None:
        write_json_atomic(config.out, {"device": str(device), "batch": config.batch, "repeats": config.repeats,
                                       "image_size": config.image_size, "results": results})
    return 0


if __name__ == "__main__":
    sys.exit(main())
