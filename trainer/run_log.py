"""Rank 0's record of a run: progress bar, tensorboard scalars and images, ``metrics.jsonl``, ``config.yaml`` and
``summary.json``, all kept consistent across a resume (later steps of a crashed run are dropped and redone)."""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import torch
from tqdm import tqdm

from sam2act_ms.utils.image import encode_png
from sam2act_ms.utils.io import atomic_path, write_bytes_atomic, write_json_atomic
from sam2act_ms.utils.provenance import code_state, machine
from trainer.checkpoint import checkpoint_path
from trainer.config import config_yaml
from trainer.distributed import Dist, mean_over_ranks


class RunLog:
    """Opened at the step a run starts from: every rank averages its metrics over ``run.log_every`` steps (and
    over the ranks); rank 0 writes them. Tensorboard purges the events after ``start`` (``purge_step``) and
    ``metrics.jsonl`` drops its later lines, so a resumed run holds each step once."""

    def __init__(self, stage: str, config: Any, start: int, seconds_before: float, ctx: Dist):
        self.stage, self.config, self.run, self.start, self.ctx = stage, config, config.run, start, ctx
        self.seconds_before = seconds_before  # wall time of the steps before ``start`` (earlier runs)
        self.run_dir = Path(self.run.dir)
        self.writer = None
        self.window: list[dict[str, float]] = []
        self.last: dict[str, float] = {}
        self.last_eval: dict[str, float] | None = None
        self.t0 = time.perf_counter()
        self.code = code_state()  # read now, at the start: what this run trains with (checkpoints record it too)
        if ctx.is_main:
            from torch.utils.tensorboard import SummaryWriter

            self.run_dir.mkdir(parents=True, exist_ok=True)
            kept = truncate_metrics(self.run_dir, start)
            # A resume past the last logged step (killed after its checkpoint, before summary.json) still
            # reports the run's last metrics, from the lines it keeps.
            self.last = last_logged(kept, "train")
            self.last_eval = last_logged(kept, "eval") or None
            (self.run_dir / "config.yaml").write_text(config_yaml(config))
            self.writer = SummaryWriter(str(self.run_dir / "tensorboard"), purge_step=start + 1)  # steps 1-based
        self.bar = tqdm(total=self.run.steps, initial=start, desc=stage, unit="step", disable=not ctx.is_main)

    def train_step(self, done: int, metrics: dict[str, float]) -> None:
        """After step ``done`` (1-based): logs the average every ``run.log_every`` steps and at the last step."""
        self.window.append(metrics)
        self.bar.update(1)
        if done % self.run.log_every and done != self.run.steps:
            return
        self.last = mean_over_ranks({k: sum(m[k] for m in self.window) / len(self.window) for k in self.window[0]},
                                    self.ctx)
        self.window = []
        self.scalars(done, self.last, "train")
        self.bar.set_postfix(loss=f"{self.last['loss']:.4f}")

    def scalars(self, step: int, metrics: dict[str, float], prefix: str) -> None:
        if prefix == "eval":
            self.last_eval = metrics
        if self.writer is None:
            return
        for k, v in metrics.items():
            self.writer.add_scalar(f"{prefix}/{k}", v, step)
        with open(self.run_dir / "metrics.jsonl", "a") as f:
            f.write(json.dumps({"step": step, **{f"{prefix}/{k}": v for k, v in metrics.items()}}) + "\n")

    def image(self, step: int, tag: str, image_hwc: torch.Tensor) -> None:
        """A (H, W, 3) [0, 1] picture: to tensorboard and as ``images/<tag>_<step>.png``."""
        if self.writer is None:
            return
        image = image_hwc.clamp(0, 1).cpu()
        self.writer.add_image(tag, image, step, dataformats="HWC")
        png = encode_png((image.numpy() * 255).round().astype("uint8"))
        write_bytes_atomic(self.run_dir / "images" / f"{tag.replace('/', '_')}_{step:07d}.png", png)

    def train_seconds(self) -> float:
        """Wall seconds of training so far, earlier runs of this run.dir included (what checkpoints record)."""
        return self.seconds_before + time.perf_counter() - self.t0

    def finish(self, done: int, interrupted: bool, extra: dict) -> dict:
        """Closes the writers -> the run summary (rank 0 also writes it to ``summary.json``): ``seconds`` over
        every run that led to step ``done``, ``steps_per_second`` of this one, and where it ran: ``code`` (commit,
        dirty) and ``machine`` (``sam2act_ms.utils.provenance``)."""
        self.bar.close()
        seconds = time.perf_counter() - self.t0
        summary = {"stage": self.stage, "steps": done, "target_steps": self.run.steps, "resumed_from": self.start,
                   "interrupted": interrupted, "world_size": self.ctx.world_size,
                   "seconds": round(self.seconds_before + seconds, 2), "seconds_this_run": round(seconds, 2),
                   "steps_per_second": (round((done - self.start) / seconds, 3)
                                        if seconds > 0 and done > self.start else None),
                   "final": self.last, **({} if self.last_eval is None else {"eval": self.last_eval}),
                   "checkpoint": str(checkpoint_path(self.run.dir)), "code": self.code, "machine": machine(),
                   **extra}
        if self.writer is not None:
            self.writer.close()
            write_json_atomic(self.run_dir / "summary.json", summary)
        return summary


def completed_summary(run_dir: str | Path, start: int, steps: int) -> dict | None:
    """The summary of a run that already reached ``steps`` (so the same command again does nothing), else None."""
    path = Path(run_dir) / "summary.json"
    if start == steps and path.exists():
        return json.loads(path.read_text())
    return None


def truncate_metrics(run_dir: str | Path, step: int) -> list[dict]:
    """On resume from ``step``: drop the metric lines of later steps (written before a crash; they are redone).
    Returns the lines kept, oldest first."""
    path = Path(run_dir) / "metrics.jsonl"
    if not path.exists():
        return []
    kept = [line for line in path.read_text().splitlines() if line and json.loads(line)["step"] <= step]
    with atomic_path(path) as tmp:
        tmp.write_text("".join(line + "\n" for line in kept))
    return [json.loads(line) for line in kept]


def last_logged(records: list[dict], prefix: str) -> dict[str, float]:
    """The newest of ``records`` (``metrics.jsonl`` lines) with ``<prefix>/`` metrics, without the prefix."""
    for record in reversed(records):
        metrics = {k.split("/", 1)[1]: v for k, v in record.items() if k.startswith(f"{prefix}/")}
        if metrics:
            return metrics
    return {}


def heatmap_picture(images: torch.Tensor, logits: torch.Tensor, target_uv: torch.Tensor | None) -> torch.Tensor:
    """One sample's virtual views (V, 10, S, S) + heatmap logits (V, S, S) -> (S, V*S, 3) RGB in [0, 1]:
    the rendered colours with the predicted heatmap in red (per-view softmax over its peak) and the target pixel
    (``target_uv`` (V, 2), column-row) as a green dot."""
    rgb = images[:, 3:6].float().clamp(0, 1)
    prob = logits.float().flatten(1).softmax(-1).view_as(logits)
    prob = prob / prob.amax(dim=(-2, -1), keepdim=True).clamp_min(1e-12)
    out = rgb * (1 - 0.6 * prob[:, None])
    out[:, 0] += 0.6 * prob
    if target_uv is not None:
        size = logits.shape[-1]
        uv = target_uv.round().long().clamp(0, size - 1)
        for v in range(out.shape[0]):
            u, r = uv[v].tolist()
            out[v, :, max(r - 1, 0):r + 2, max(u - 1, 0):u + 2] = torch.tensor([0.0, 1.0, 0.0])[:, None, None]
    return out.clamp(0, 1).permute(2, 0, 3, 1).reshape(out.shape[-2], -1, 3)
