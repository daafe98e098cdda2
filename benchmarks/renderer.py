"""Benchmark of the observation pipeline: camera fusion, the virtual-view renderer and the heatmap lifting.

    python -m benchmarks.renderer [sizes=[224,112]] [batches=[1,8]] [repeats=5] [devices=[cpu]]

Times, per sample (batch 1) and per batch of 8, on CPU and on CUDA when present: fusing five 128^2 RGB-D cameras
(an analytic tabletop scene), rendering the three virtual views at each size with ``OrthoRenderer``, the same with
``reference_render`` (:mod:`benchmarks.reference_renderer`, the straightforward renderer: a z-buffer scatter per
sample and view, then a second scatter that picks the nearest point's index), and ``HeatmapTo3D`` on peaked
(Gaussian target) and flat (worst case) heatmaps. Every fast image is checked to equal the reference one.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass

from sam2act_ms.utils.cli import InputError, at_least, command_name, input_errors, one_of, parse_command, setting
from sam2act_ms.utils.device import DEVICES

PROG = "benchmarks.renderer"


@dataclass
class RendererBenchConfig:
    sizes: list[int] = setting(factory=lambda: [224, 112], help="virtual view sizes (pixels)")
    batches: list[int] = setting(factory=lambda: [1, 8], help="batch sizes timed")
    splat_radius: int = setting(0, help="radius (pixels) of the disk each point is drawn as")
    repeats: int = setting(5, help="timed calls of each step (median reported), after a warm-up")
    devices: list[str] | None = setting(None, help="devices timed, each auto, cpu or cuda (null: cpu, plus cuda "
                                                   "when available)")

    def check(self) -> None:
        for name in ("sizes", "batches"):
            if not getattr(self, name):
                raise InputError(f"{name} is empty; give at least one")
            for value in getattr(self, name):
                at_least(name, value, 1)
        at_least("splat_radius", self.splat_radius, 0)
        at_least("repeats", self.repeats, 1)
        for device in self.devices or ():
            one_of("devices", device, DEVICES)


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, RendererBenchConfig, argv)
    from sam2act_ms.utils.device import resolve_device

    with input_errors(command_name(PROG)):
        devices = [resolve_device(name, "devices") for name in config.devices or ("cpu", "auto")]
    from benchmarks.renderer_timing import print_device_table

    for device in dict.fromkeys(devices):  # cpu and auto are one device on a machine without CUDA
        print_device_table(device, config.sizes, config.batches, config.splat_radius, config.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())
