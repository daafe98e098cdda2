"""Profile one stage-1 training step on real replay samples: where the CPU time of a step goes, and samples/s;
then stage 2's windows per CPU-second.

    python -m trainer.bench [replay=data/memorybench/replay/ReopenDrawer-v1] [batch_size=8] [threads=[1,2]]
                            [repeats=5] [model=configs/model/sam2act_cpu.yaml] [variants=[eager,bf16,math,compile]]

Times, per step, each part in the order the trainer runs it: drawing the transitions (TorchRL sampler + memory
map), building the batch (camera fusion, SE(3) augmentation, proprio, instruction features), and the model's
forward split into coarse rendering, the coarse SAM2 encoder, the coarse MVT (encode + decode), and the fine branch
(zoomed rendering, encoder, MVT, heads), then loss + backward + optimizer step. Each part is timed by process CPU
time (summed over threads: stable on a shared machine) and wall time; medians over ``repeats`` steps after one
warm-up. The forward parts are timed in a separate no-grad pass of the same batch, so backward is the full step
minus that forward. Prints a Markdown table per thread count, then (``operators=N``) the N operators with the most
self CPU time in ``repeats`` whole training steps under ``torch.profiler`` (forward ops by their aten name,
backward ones by their autograd node), per step. ``variants=[...]``: the same training steps (same seed, same
batches) as trained (``eager``) and with one change each (``VARIANTS``: bf16 autocast, the math attention kernel,
``torch.compile``), each after its first step (a compile's), then ``eager`` again to show the machine's drift; with
each its loss after the steps, so a change that trains differently shows. Stage 2 (``window``, 0: skip): one
window per step of a fresh SAM2Act+ frozen for stage 2, with every step's coarse features computed (as with augmentation) and with them kept
(``trainer.stage2_features``, as without: measured once every drawn transition is kept), at each thread count.
"""
from __future__ import annotations

import contextlib
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from sam2act_ms.utils.cli import (InputError, MissingInputError, at_least, check_input_file, command_name,
                                  input_errors, parse_command, setting)

if TYPE_CHECKING:
    from sam2act_ms.data.replay_buffers import KeyframeReplay
    from sam2act_ms.models.config import SAM2ActConfig

PROG = "trainer.bench"
VARIANTS = {  # what a stage-1 step runs with, besides the trained code (``variants``)
    "eager": "as trained",
    "bf16": "torch.autocast('cpu', dtype=torch.bfloat16) around forward and backward",
    "math": "the math attention kernel (SDPBackend.MATH) instead of the flash one",
    "compile": "torch.compile (inductor) of the encoder, every MVT transformer layer and both upsamplers",
}


@dataclass
class BenchConfig:
    replay: str = setting("data/memorybench/replay/ReopenDrawer-v1", help="a built replay (the trainer's data.replay)")
    model: str = setting("configs/model/sam2act_cpu.yaml", help="model config YAML")
    batch_size: int = setting(8, help="transitions per step")
    threads: list[int] = setting(factory=lambda: [1, 2], help="torch CPU thread counts, one table each")
    repeats: int = setting(5, help="timed steps (median), after one warm-up")
    plus_model: str = setting("configs/model/sam2act_plus_cpu.yaml", help="stage-2 model config YAML")
    window: int = setting(14, help="stage-2 window length (keyframes per window; 0: no stage-2 table)")
    operators: int = setting(15, help="the top N operators by self CPU time of a training step, from torch.profiler "
                                      "at the first thread count (0: no operator table)")
    variants: list[str] = setting(factory=list, help=f"stage-1 steps per CPU-second with each of {list(VARIANTS)} at "
                                                     "the first thread count, eager again last ([]: none)")

    def check(self) -> None:
        check_input_file(self.model, "model")
        if not Path(self.replay).is_dir():
            raise MissingInputError(f"replay={self.replay!r}: no such folder; make demo or a stage-1 run builds one")
        at_least("batch_size", self.batch_size, 1)
        if not self.threads:
            raise InputError("threads is empty; give at least one thread count")
        for threads in self.threads:
            at_least("threads", threads, 1)
        at_least("repeats", self.repeats, 1)
        at_least("window", self.window, 0)
        if self.window:
            check_input_file(self.plus_model, "plus_model")
        at_least("operators", self.operators, 0)
        unknown = [v for v in self.variants if v not in VARIANTS]
        if unknown:
            raise InputError(f"variants: unknown {unknown}; allowed: {list(VARIANTS)}")


def _timed(fn: Callable[[], object]) -> tuple[object, float, float]:
    start, start_cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - start, time.process_time() - start_cpu


def _fresh_training(replay: KeyframeReplay, cfg: SAM2ActConfig, batch_size: int) -> tuple:
    """(policy, AdamW, transition buffer, augmentation generator), seeded: a fresh stage-1 training."""
    import torch

    from sam2act_ms.models.policy import build_policy

    torch.manual_seed(0)
    policy = build_policy(cfg).train()
    optimizer = torch.optim.AdamW([p for p in policy.parameters() if p.requires_grad], lr=1e-4)
    buffer = replay.transition_buffer(batch_size, torch.Generator().manual_seed(0))
    return policy, optimizer, buffer, torch.Generator().manual_seed(1)


def _variant_context(variant: str) -> contextlib.AbstractContextManager:
    import torch

    if variant == "bf16":
        return torch.autocast("cpu", dtype=torch.bfloat16)
    if variant == "math":
        from torch.nn.attention import SDPBackend, sdpa_kernel

        return sdpa_kernel([SDPBackend.MATH])
    return contextlib.nullcontext()


def _train_step(policy, optimizer, batch, variant: str = "eager") -> float:
    """One optimizer step of ``policy.compute_loss(batch)``, forward and backward under ``variant``'s context
    (``VARIANTS``) -> the loss."""
    optimizer.zero_grad(set_to_none=True)
    with _variant_context(variant):
        loss, metrics = policy.compute_loss(batch)
        loss.backward()
    optimizer.step()
    return metrics["loss"]


def top_operators(replay: KeyframeReplay, cfg: SAM2ActConfig, batch_size: int, steps: int,
                  top: int) -> list[tuple[str, float, float, int]]:
    """-> [(operator, self CPU ms per step, share of all self CPU time, calls per step)] of the ``top`` operators
    of ``steps`` whole training steps (draw, batch, forward, backward, optimizer) after one warm-up."""
    import torch
    from torch.profiler import ProfilerActivity
    from torch.profiler import profile as torch_profile

    from trainer.batch import model_batch
    from trainer.config import AugmentConfig

    policy, optimizer, buffer, generator = _fresh_training(replay, cfg, batch_size)

    def train_step() -> None:
        _train_step(policy, optimizer, model_batch(buffer.sample(), replay.instructions, policy.instructions, cfg,
                                                   AugmentConfig(), generator, torch.device("cpu")))

    train_step()
    with torch_profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(steps):
            train_step()
    events = [e for e in prof.key_averages() if e.self_cpu_time_total > 0]
    total = sum(e.self_cpu_time_total for e in events)
    ranked = sorted(events, key=lambda e: e.self_cpu_time_total, reverse=True)[:top]
    return [(e.key, e.self_cpu_time_total / steps / 1e3, e.self_cpu_time_total / total, round(e.count / steps))
            for e in ranked]


def variant_steps(replay: KeyframeReplay, cfg: SAM2ActConfig, batch_size: int, steps: int,
                  variant: str) -> dict[str, float]:
    """``steps`` + 1 stage-1 training steps of a fresh policy with ``variant`` (``VARIANTS``), the same batches for
    every variant -> {"first_s": wall s of the first step (a compile's, in its worker processes too), "step_s":
    median CPU s of the others, "loss": the last step's loss}."""
    import torch

    from trainer.batch import model_batch
    from trainer.config import AugmentConfig

    policy, optimizer, buffer, generator = _fresh_training(replay, cfg, batch_size)
    if variant == "compile":
        branches = (policy.coarse, policy.fine)
        for module in [policy.encoder, *(b.upsampler for b in branches),
                       *(layer for b in branches for layer in [*b.per_view_layers, *b.joint_layers])]:
            if module is not None:
                module.compile(dynamic=False)
    batches = [model_batch(buffer.sample(), replay.instructions, policy.instructions, cfg, AugmentConfig(),
                           generator, torch.device("cpu")) for _ in range(steps + 1)]
    timed = [_timed(lambda: _train_step(policy, optimizer, batch, variant)) for batch in batches]  # (loss, wall, cpu)
    return {"first_s": timed[0][1], "step_s": statistics.median(cpu for _, _, cpu in timed[1:]),
            "loss": timed[-1][0]}


def profile(replay: KeyframeReplay, cfg: SAM2ActConfig, batch_size: int,
            repeats: int) -> dict[str, tuple[float, float]]:
    """-> {part: (median wall s, median CPU s)} of one training step at ``batch_size`` of a fresh policy of
    ``cfg`` on ``replay``."""
    import torch

    from trainer.batch import model_batch
    from trainer.config import AugmentConfig

    policy, optimizer, buffer, generator = _fresh_training(replay, cfg, batch_size)
    parts: dict[str, list[tuple[float, float]]] = {}

    def record(name: str, wall: float, cpu: float) -> None:
        parts.setdefault(name, []).append((wall, cpu))

    for step in range(repeats + 1):
        sample, *t = _timed(buffer.sample)
        batch, *tb = _timed(lambda: model_batch(sample, replay.instructions, policy.instructions, cfg,
                                                AugmentConfig(), generator, torch.device("cpu")))
        with torch.no_grad():
            (images, _), *tr = _timed(lambda: policy.render_coarse(batch))
            levels, *te = _timed(lambda: policy.encode_images(images))
            _, *tm = _timed(lambda: policy.coarse.decode(policy.coarse.encode(
                images, levels, batch["proprio"].float(), batch["lang_tokens"].float(), batch["lang_mask"])))
            _, *tf = _timed(lambda: policy(batch, use_targets=True))

        _, *ts = _timed(lambda: _train_step(policy, optimizer, batch))
        if step == 0:
            continue  # warm-up
        coarse = [a + b + c for a, b, c in zip(tr, te, tm)]
        record("draw transitions", *t)
        record("batch: fusion, augmentation, proprio, language", *tb)
        record("coarse rendering", *tr)
        record("coarse SAM2 encoder", *te)
        record("coarse MVT", *tm)
        record("fine branch (render, encoder, MVT, heads)", *[max(f - c, 0.0) for f, c in zip(tf, coarse)])
        record("loss + backward + optimizer step", *[max(s - f, 0.0) for s, f in zip(ts, tf)])
        record("training step (batch + step)", *[a + b for a, b in zip(tb, ts)])
    return {name: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v)) for name, v in parts.items()}


def stage2_windows(replay: KeyframeReplay, plus_model: str, window: int, repeats: int) -> dict[str, float]:
    """-> {"computed": median CPU s, "kept": median CPU s} of one stage-2 step (one window: forward, backward,
    optimizer) of a fresh SAM2Act+ frozen for stage 2, with the window's coarse features computed in the step and
    with them kept (``FrozenCoarseFeatures``, every transition of the drawn windows kept beforehand)."""
    import torch

    from sam2act_ms.models.sam2act_plus import build_sam2act_plus, load_plus_config
    from trainer.batch import window_batch
    from trainer.config import AugmentConfig
    from trainer.stage2_features import FrozenCoarseFeatures

    torch.manual_seed(0)
    plus = build_sam2act_plus(load_plus_config(plus_model)).train()
    plus.freeze_for_stage2()
    optimizer = torch.optim.AdamW(list(plus.stage2_parameters()), lr=1e-4)
    windows = replay.window_buffer(window, 1, torch.Generator().manual_seed(0))
    samples = [windows.sample() for _ in range(repeats + 1)]  # repeats + 1 different windows, the first a warm-up
    augment, cpu = AugmentConfig(enabled=False), torch.device("cpu")
    kept = FrozenCoarseFeatures(plus, replay.instructions, augment, cpu)
    for sample in samples:
        kept.window(sample, 1)

    def step(inputs: tuple) -> None:
        optimizer.zero_grad(set_to_none=True)
        plus.forward_window(*inputs)[0].backward()
        optimizer.step()

    times: dict[str, list[float]] = {"computed": [], "kept": []}
    for sample in samples:
        batch = lambda: (window_batch(sample, 1, replay.instructions, plus.policy.instructions,  # noqa: E731
                                      plus.policy.cfg, augment, None, cpu),)
        times["computed"].append(_timed(lambda: step(batch()))[2])
        times["kept"].append(_timed(lambda: step(kept.window(sample, 1)))[2])
    return {name: statistics.median(v[1:]) for name, v in times.items()}


def main(argv: list[str] | None = None) -> int:
    config = parse_command(PROG, __doc__, BenchConfig, argv)
    import torch

    from sam2act_ms.data.replay import RECORD_NAME
    from sam2act_ms.data.replay_buffers import KeyframeReplay
    from sam2act_ms.models.config import load_model_config

    with input_errors(command_name(PROG)):
        cfg = load_model_config(config.model)
        if not (Path(config.replay) / RECORD_NAME).is_file():
            raise MissingInputError(f"replay={config.replay!r} is not a built replay (no {RECORD_NAME}); make demo "
                                    "or a stage-1 run builds one")
    replay = KeyframeReplay(config.replay)
    for threads in config.threads:
        torch.set_num_threads(threads)
        result = profile(replay, cfg, config.batch_size, config.repeats)
        step_wall, step_cpu = result["training step (batch + step)"]
        print(f"\n{threads} thread(s), batch {config.batch_size}: {config.batch_size / step_wall:.1f} samples/s "
              f"(wall), {config.batch_size / step_cpu:.1f} samples per CPU-second\n")
        print("| part | wall ms | CPU ms | share of the step's CPU time |\n|---|---|---|---|")
        for name, (wall, cpu) in result.items():
            print(f"| {name} | {1e3 * wall:.0f} | {1e3 * cpu:.0f} | {100 * cpu / step_cpu:.0f}% |")
    if config.window:
        print(f"\nstage 2, one window of {config.window} per step: windows per CPU-second\n")
        print("| threads | coarse features computed every step (augmentation on) | kept (augmentation off) |\n"
              "|---|---|---|")
        for threads in config.threads:
            torch.set_num_threads(threads)
            t = stage2_windows(replay, config.plus_model, config.window, config.repeats)
            print(f"| {threads} | {1 / t['computed']:.2f} | {1 / t['kept']:.2f} |")
    if config.variants:
        torch.set_num_threads(config.threads[0])
        print(f"\nstage 1, {config.threads[0]} thread(s), batch {config.batch_size}, {config.repeats} steps after a "
              "first one, the same batches: samples per CPU-second\n")
        print("| variant | what changes | first step, wall s | step, CPU ms | samples per CPU-second | loss after |\n"
              "|---|---|---|---|---|---|")
        for variant in [*config.variants, *(["eager"] if config.variants[-1] != "eager" else [])]:
            t = variant_steps(replay, cfg, config.batch_size, config.repeats, variant)
            print(f"| {variant} | {VARIANTS[variant]} | {t['first_s']:.1f} | {1e3 * t['step_s']:.0f} | "
                  f"{config.batch_size / t['step_s']:.1f} | {t['loss']:.4f} |", flush=True)
    if config.operators:
        torch.set_num_threads(config.threads[0])
        rows = top_operators(replay, cfg, config.batch_size, config.repeats, config.operators)
        print(f"\ntorch.profiler, {config.threads[0]} thread(s), batch {config.batch_size}, {config.repeats} steps: "
              f"the top {len(rows)} operators by self CPU time\n")
        print("| operator | self CPU ms per step | share | calls per step |\n|---|---|---|---|")
        for name, ms, share, calls in rows:
            print(f"| `{name}` | {ms:.1f} | {100 * share:.1f}% | {calls} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
