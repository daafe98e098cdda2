"""Benchmark the SAM2Act policy: ``policy.predict`` latency at batch 1 and the training-step time at batch 8.

    python -m benchmarks.models [models=[configs/model/sam2act_cpu.yaml]] [devices=[cpu,cuda]] [threads=1]

Inputs are synthetic but full size: 4 RGB-D cameras at 128^2 (the MemoryBench observation), fused by
``predict`` itself, and a training batch of the same fused clouds. The training step is forward + loss + backward +
AdamW step (on CPU, gradient-accumulated over micro-batches when the batch would not fit in RAM). Random
weights; the instruction goes through the real (cached) text encoder once before timing. CUDA timings synchronise
the device; CPU timings use the current torch thread count (``threads`` sets it). On a shared machine the wall
time depends on the other load, so CPU runs also report the process CPU time (summed over threads), which at
``threads=1`` is close to the wall time on an idle core.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass

from sam2act_ms.utils.cli import (InputError, at_least, check_input_file, command_name, input_errors, one_of,
                                  parse_command, setting)
from sam2act_ms.utils.device import DEVICES

PROG = "benchmarks.models"


@dataclass
class ModelsBenchConfig:
    models: list[str] = setting(factory=lambda: ["configs/model/sam2act_cpu.yaml", "configs/model/sam2act.yaml"],
                                help="model config YAMLs timed")
    devices: list[str] | None = setting(None, help="devices timed, each auto, cpu or cuda (null: cpu, plus cuda when available)")
    repeats: int = setting(3, help="timed repetitions (median reported), after 1 warm-up")
    train_batch: int = setting(8, help="samples per training step")
    threads: int | None = setting(None, help="torch CPU threads (null: torch's choice)")

    def check(self) -> None:
        if not self.models:
            raise InputError("models is empty; name at least one model config YAML")
        for path in self.models:
            check_input_file(path, "models")
        for device in self.devices or ():
            one_of("devices", device, DEVICES)
        at_least("repeats", self.repeats, 1)
        at_least("train_batch", self.train_batch, 1)
        at_least("threads", self.threads, 1)


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, ModelsBenchConfig, argv)
    import torch

    from sam2act_ms.utils.device import resolve_device

    with input_errors(command_name(PROG)):
        devices = [resolve_device(name, "devices") for name in config.devices or ("cpu", "auto")]
    from benchmarks.policy_timing import bench_config

    if config.threads:
        torch.set_num_threads(config.threads)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} CPU threads")
    print(f"{'config':34s} {'device':6s} {'params':>9s} {'trainable':>10s} {'predict b=1 (cpu time)':>24s} "
          f"{'train b=' + str(config.train_batch) + ' (cpu time)':>24s}")
    for device in dict.fromkeys(devices):  # cpu and auto are one device on a machine without CUDA
        for path in config.models:
            r = bench_config(path, device, config.repeats, config.train_batch)
            print(f"{path:34s} {device.type:6s} {r['params_M']:8.2f}M {r['trainable_M']:9.2f}M "
                  f"{r['predict_ms']:10.0f} ms ({r['predict_cpu_ms']:6.0f} ms) "
                  f"{r['train_step_ms']:10.0f} ms ({r['train_step_cpu_ms']:6.0f} ms)"
                  + (f"  as micro-batches of {r['micro_batch']}" if r["micro_batch"] < config.train_batch else ""),
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
