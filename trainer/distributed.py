"""Multi-process data parallel with plain ``torch.distributed``, and a stop request every rank agrees on.

Launch with ``torchrun`` (one process per GPU, or ``--nproc_per_node=N`` CPU processes with gloo); every rank reads
the same memory-mapped replay and draws its own samples from generators seeded by ``seed + rank``; rank 0 alone
writes checkpoints, tensorboard and metrics.
"""
from __future__ import annotations

import logging
import os
import signal
from dataclasses import dataclass
from typing import Any

import torch
import torch.distributed as dist
from torch import nn

from sam2act_ms.utils.cli import InputError
from sam2act_ms.utils.device import resolve_device

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Dist:
    rank: int
    world_size: int
    device: torch.device

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    def barrier(self) -> None:
        if self.world_size > 1:
            dist.barrier()


def init_distributed(device: str) -> Dist:
    """One process of a ``torchrun`` launch (``WORLD_SIZE`` > 1) or a single process: the rank and its device (rank 0
    warns when its CPU threads start beside another job: ``warn_if_cores_are_shared``)."""
    world_size = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    torch_device = resolve_device(device, "run.device", index=local_rank)
    use_cuda = torch_device.type == "cuda"
    if use_cuda:
        torch.cuda.set_device(torch_device)
    if world_size > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if use_cuda else "gloo")
    ctx = Dist(rank, world_size, torch_device)
    if ctx.is_main:
        warn_if_cores_are_shared(ctx)
    return ctx


def warn_if_cores_are_shared(ctx: Dist) -> bool:
    """Log a warning (-> True) when this process trains on the CPU with several intra-op threads while the 1-minute
    load average says another job already keeps a core busy: OpenMP's spin-wait makes such a step several times
    slower than one thread would be (docs/training.md, "Give a training the cores to itself")."""
    threads, cores = torch.get_num_threads(), len(os.sched_getaffinity(0))
    load = os.getloadavg()[0]
    if ctx.device.type != "cpu" or threads < 2 or load < 1.0:
        return False
    log.warning("%d intra-op threads on %d cores while the load average is %.1f (another job is running): a step "
                "then takes about 4x as long as alone; start each job with OMP_NUM_THREADS=1 to share the cores "
                "(docs/training.md)", threads, cores, load)
    return True


def close_distributed() -> None:
    if dist.is_initialized():
        dist.destroy_process_group()


def per_rank_batch(global_batch: int, world_size: int, what: str = "batch_size") -> int:
    if global_batch % world_size:
        raise InputError(f"{what}={global_batch} must be divisible by the number of processes ({world_size})")
    return global_batch // world_size


def wrap_ddp(module: nn.Module, ctx: Dist) -> nn.Module:
    if ctx.world_size == 1:
        return module
    device_ids = [ctx.device.index] if ctx.device.type == "cuda" else None
    return nn.parallel.DistributedDataParallel(module, device_ids=device_ids)


def all_ranks(obj: Any, ctx: Dist) -> list[Any]:
    """Gather a picklable object from every rank (every rank gets the list)."""
    if ctx.world_size == 1:
        return [obj]
    out: list[Any] = [None] * ctx.world_size
    dist.all_gather_object(out, obj)
    return out


def mean_over_ranks(metrics: dict[str, float], ctx: Dist) -> dict[str, float]:
    if ctx.world_size == 1:
        return metrics
    keys = sorted(metrics)
    values = torch.tensor([metrics[k] for k in keys], dtype=torch.float64,
                          device=ctx.device if ctx.device.type == "cuda" else "cpu")
    dist.all_reduce(values)
    return {k: float(v) / ctx.world_size for k, v in zip(keys, values.tolist())}


def rank_generators(seed: int, rank: int, step: int = 0) -> dict[str, torch.Generator]:
    """This rank's random streams: which samples to draw and how to augment them."""
    return {name: torch.Generator().manual_seed(seed * 1_000_003 + 7919 * rank + 104_729 * step + i)
            for i, name in enumerate(("sampler", "augment"))}


class GracefulStop:
    """First Ctrl-C / SIGTERM: finish the current step, checkpoint, stop. A second one aborts at once."""

    def __init__(self) -> None:
        self.requested = False
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> "GracefulStop":
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous = signal.getsignal(sig)
            if previous is signal.SIG_IGN:  # e.g. SIGINT of a background job: stays ignored, as Python leaves it
                continue
            self._previous[sig] = previous
            signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc: Any) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)

    def _handle(self, signum: int, frame: Any) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        log.warning("stop requested (%s): finishing this step and checkpointing; again to abort",
                    signal.Signals(signum).name)

    def agreed(self, ctx: Dist) -> bool:
        """Whether any rank was asked to stop (every rank takes the same decision at the same step)."""
        if ctx.world_size == 1:
            return self.requested
        flag = torch.tensor([float(self.requested)], device=ctx.device if ctx.device.type == "cuda" else "cpu")
        dist.all_reduce(flag)
        return bool(flag.item() > 0)
