"""What stage 1 and stage 2 share: configs, torch.distributed set-up, optimizer and schedule, checkpoints, logging.

Multi-process data parallel is plain ``torch.distributed``: launch with ``torchrun`` (one process per GPU, or
``--nproc_per_node=N`` CPU processes with gloo); every rank reads the same memory-mapped replay and draws its own
samples from a generator seeded by ``seed + rank``; rank 0 alone writes checkpoints, tensorboard and metrics.
"""
from __future__ import annotations

import json
import logging
import math
import os
import shutil
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import torch
import torch.distributed as dist
from torch import nn

from tqdm import tqdm

from sam2act_ms.utils.cli import InputError, MissingInputError
from sam2act_ms.utils.config import apply_overrides, from_dict, load_yaml, to_dict
from sam2act_ms.utils.io import atomic_path, write_bytes_atomic, write_json_atomic

log = logging.getLogger(__name__)

CHECKPOINT_DIR = "checkpoints"
LAST = "last.pt"
MEMORYBENCH = ["ReopenDrawer-v1", "PutBlockBack-v1", "RearrangeBlock-v1"]


@dataclass
class DataConfig:
    demos: str = "data/demos"  # tasks.generate's --out: <demos>/<task>/episodes
    tasks: list[str] = field(default_factory=lambda: list(MEMORYBENCH))
    replay: str = "data/replay"  # where the memory-mapped keyframe replay is built (once, by rank 0)
    episodes_per_task: int | None = None  # the first N successful episodes per task, by seed; None: all
    starts_every: int = 10  # dense start frames (a multiple of the demos' --obs-every)
    chain_fraction: float | None = 0.75  # stage 1: share of keyframe-chain states per task; None: as stored
    task_uniform: bool = True  # stage 1: every task drawn equally often
    eval_demos: str | None = None  # held-out demos root (<root>/<task>/episodes) for run.eval_every's metrics
    eval_episodes: int | None = None  # the first N of them per task; None: all


@dataclass
class OptimConfig:
    """LAMB (the paper's optimizer, timm's pure-PyTorch implementation) or AdamW, with RVT-2's linear warm-up +
    cosine schedule."""

    name: str = "lamb"  # lamb | adamw
    lr_per_sample: float = 1.25e-5  # lr = lr_per_sample x global batch size, as RVT-2 / SAM2Act scale it
    weight_decay: float = 1e-4
    betas: tuple[float, float] = (0.9, 0.999)
    warmup_steps: int = 2000
    min_lr_ratio: float = 0.01  # cosine decays to lr x this
    grad_clip: float | None = None


@dataclass
class RunConfig:
    dir: str = "runs/stage1"
    steps: int = 1000
    seed: int = 0
    log_every: int = 10
    image_every: int = 200  # tensorboard heatmap images; 0: never
    checkpoint_every: int = 200
    eval_every: int = 0  # open-loop metrics (eval.offline) on data.eval_demos every N steps and at the last; 0: never
    device: str = "auto"  # auto: cuda (the rank's local GPU) when available, else cpu


def check_positive(**values: int) -> None:
    for name, value in values.items():
        if value < 1:
            raise InputError(f"{name} must be >= 1, got {value}")


# --------------------------------------------------------------------------------------------------- distributed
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
    """One process of a ``torchrun`` launch (``WORLD_SIZE`` > 1) or a single process: the rank and its device."""
    world_size = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    if device not in ("auto", "cpu", "cuda"):
        raise InputError(f"run.device must be auto, cpu or cuda, got {device!r}")
    use_cuda = device == "cuda" or (device == "auto" and torch.cuda.is_available())
    if use_cuda and not torch.cuda.is_available():
        raise InputError("run.device=cuda but no CUDA device is available; use run.device=auto or cpu")
    torch_device = torch.device(f"cuda:{local_rank}") if use_cuda else torch.device("cpu")
    if use_cuda:
        torch.cuda.set_device(torch_device)
    if world_size > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if use_cuda else "gloo")
    return Dist(rank, world_size, torch_device)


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


# --------------------------------------------------------------------------------------------------- optimization
def build_optimizer(params: Iterator[nn.Parameter], cfg: OptimConfig, global_batch: int, total_steps: int
                    ) -> tuple[torch.optim.Optimizer, torch.optim.lr_scheduler.LambdaLR]:
    params = [p for p in params if p.requires_grad]
    if not params:
        raise ValueError("nothing to train: no parameter requires grad")
    lr = cfg.lr_per_sample * global_batch
    if cfg.name == "lamb":
        from timm.optim import Lamb

        optimizer: torch.optim.Optimizer = Lamb(params, lr=lr, betas=tuple(cfg.betas), weight_decay=cfg.weight_decay)
    elif cfg.name == "adamw":
        optimizer = torch.optim.AdamW(params, lr=lr, betas=cfg.betas, weight_decay=cfg.weight_decay)
    else:
        raise ValueError(f"optim.name={cfg.name!r} is unknown; allowed: lamb, adamw")
    warmup = max(0, min(cfg.warmup_steps, total_steps - 1))

    def factor(step: int) -> float:
        if step < warmup:
            return (step + 1) / warmup
        progress = (step - warmup) / max(1, total_steps - warmup)
        return cfg.min_lr_ratio + (1 - cfg.min_lr_ratio) * 0.5 * (1 + math.cos(math.pi * min(progress, 1.0)))

    return optimizer, torch.optim.lr_scheduler.LambdaLR(optimizer, factor)


def clip_and_step(loss: torch.Tensor, optimizer: torch.optim.Optimizer,
                  scheduler: torch.optim.lr_scheduler.LambdaLR, params: list[nn.Parameter],
                  grad_clip: float | None) -> float:
    """backward, optional clipping, optimizer and schedule step -> the gradient norm (before clipping)."""
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    grads = [p.grad for p in params if p.grad is not None]
    norm = torch.nn.utils.get_total_norm(grads)
    if grad_clip is not None:
        torch.nn.utils.clip_grads_with_norm_(params, grad_clip, norm)
    optimizer.step()
    scheduler.step()
    return float(norm)


# --------------------------------------------------------------------------------------------------- checkpoints
def checkpoint_path(run_dir: str | Path, step: int | None = None) -> Path:
    name = LAST if step is None else f"step_{step:07d}.pt"
    return Path(run_dir) / CHECKPOINT_DIR / name


def save_checkpoint(run_dir: str | Path, step: int, stage: str, config: Any, model_config: Any,
                    model: nn.Module, optimizer: torch.optim.Optimizer,
                    scheduler: torch.optim.lr_scheduler.LambdaLR, rng_states: list[dict], keep: bool,
                    data_info: dict) -> Path:
    """Atomically write ``last.pt`` (and ``step_<n>.pt`` when ``keep``): everything a resume needs, per rank RNG,
    and ``data_info`` (what the evaluator must reproduce: cameras, image size, tasks, instructions)."""
    state = {
        "stage": stage, "step": step, "config": to_dict(config), "model_config": to_dict(model_config),
        "data": data_info,
        "model": model.state_dict(), "optimizer": optimizer.state_dict(), "scheduler": scheduler.state_dict(),
        "rng": rng_states, "saved_at": time.time(),
    }
    last = checkpoint_path(run_dir)
    with atomic_path(last) as tmp:
        torch.save(state, tmp)
    if keep:  # the same bytes: copy instead of serializing the state a second time
        with atomic_path(checkpoint_path(run_dir, step)) as tmp:
            shutil.copyfile(last, tmp)
    return last


def load_checkpoint(path: str | Path, map_location: str | torch.device = "cpu") -> dict:
    path = Path(path)
    if not path.is_file():
        raise MissingInputError(f"checkpoint not found: {path}")
    try:
        state = torch.load(path, map_location=map_location, weights_only=False)
    except Exception as e:  # noqa: BLE001 - torch raises several types for a damaged file
        raise InputError(f"{path} is not a readable checkpoint ({type(e).__name__}: {e})") from e
    missing = {"stage", "step", "model", "model_config"} - set(state) if isinstance(state, dict) else {"all"}
    if missing:
        raise InputError(f"{path} is not a sam2act-ms training checkpoint (missing {sorted(missing)})")
    return state


def capture_rng(generators: dict[str, torch.Generator]) -> dict:
    """This rank's random state: torch's global CPU RNG (dropout, fine-view noise), CUDA's, and named generators."""
    state = {"torch": torch.get_rng_state(), "generators": {k: g.get_state() for k, g in generators.items()}}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def restore_rng(state: dict, generators: dict[str, torch.Generator]) -> None:
    torch.set_rng_state(state["torch"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])
    for name, g in generators.items():
        g.set_state(state["generators"][name])


EVAL_KEYS = ("run.eval_every", "data.eval_demos", "data.eval_episodes")
"""Settings of the open-loop metrics: they never change training, so a run resumes with other values (or with a
checkpoint written before they existed)."""


def compare_configs(saved: dict, current: Any, ignore: tuple[str, ...] = ("run.steps", *EVAL_KEYS)) -> list[str]:
    """Differences between a checkpoint's config and this run's (resume guard): ``"key.sub: old -> new"``."""
    return config_differences(saved, to_dict(current), ignore)


def config_differences(a: dict, b: dict, ignore: tuple[str, ...] = ()) -> list[str]:
    """``"key.sub: a -> b"`` for every leaf that differs between two nested config dicts (tuples equal lists)."""
    diffs: list[str] = []

    def walk(a: Any, b: Any, prefix: str) -> None:
        if isinstance(a, dict) and isinstance(b, dict):
            for k in sorted(set(a) | set(b)):
                walk(a.get(k), b.get(k), f"{prefix}.{k}" if prefix else k)
        elif prefix not in ignore and _normal(a) != _normal(b):
            diffs.append(f"{prefix}: {a!r} -> {b!r}")

    walk(a, b, "")
    return diffs


def _normal(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


# --------------------------------------------------------------------------------------------------- logging
class RunLogger:
    """Rank 0's record of a run: tensorboard scalars / images, ``metrics.jsonl`` (one line per logged step)."""

    def __init__(self, run_dir: str | Path, enabled: bool):
        self.enabled = enabled
        self.run_dir = Path(run_dir)
        self.writer = None
        if enabled:
            from torch.utils.tensorboard import SummaryWriter

            self.run_dir.mkdir(parents=True, exist_ok=True)
            self.writer = SummaryWriter(str(self.run_dir / "tensorboard"))

    def scalars(self, step: int, metrics: dict[str, float], prefix: str = "train") -> None:
        if not self.enabled:
            return
        for k, v in metrics.items():
            self.writer.add_scalar(f"{prefix}/{k}", v, step)
        with open(self.run_dir / "metrics.jsonl", "a") as f:
            f.write(json.dumps({"step": step, **{f"{prefix}/{k}": v for k, v in metrics.items()}}) + "\n")

    def image(self, step: int, tag: str, image_hwc: torch.Tensor) -> None:
        """A (H, W, 3) [0, 1] picture: to tensorboard and as ``images/<tag>_<step>.png``."""
        if not self.enabled:
            return
        image = image_hwc.clamp(0, 1).cpu()
        self.writer.add_image(tag, image, step, dataformats="HWC")
        import cv2

        rgb = (image.numpy() * 255).round().astype("uint8")
        ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        if ok:
            write_bytes_atomic(self.run_dir / "images" / f"{tag.replace('/', '_')}_{step:07d}.png", buf.tobytes())

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


def truncate_metrics(run_dir: str | Path, step: int) -> None:
    """On resume from ``step``: drop the metric lines of later steps (written before a crash; they are redone)."""
    path = Path(run_dir) / "metrics.jsonl"
    if not path.exists():
        return
    kept = [line for line in path.read_text().splitlines() if line and json.loads(line)["step"] <= step]
    with atomic_path(path) as tmp:
        tmp.write_text("".join(line + "\n" for line in kept))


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


def config_yaml(config: Any) -> str:
    import yaml

    return yaml.safe_dump(json.loads(json.dumps(to_dict(config))), sort_keys=False)  # json: tuples -> lists


# --------------------------------------------------------------------------------------------------- the loop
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


@dataclass
class Loop:
    """What the shared loop needs from a stage: its one training step and how to save everything."""

    stage: str
    run: RunConfig
    train_step: Callable[[int], dict[str, float]]  # step index -> metrics (floats) of this rank
    save: Callable[[int, bool], None]  # (completed steps, keep a step_<n>.pt copy); called on every rank
    log_images: Callable[[int], None] | None = None  # rank 0, every run.image_every steps
    evaluate: Callable[[int], dict[str, float]] | None = None  # rank 0, every run.eval_every steps and at the last


def run_loop(loop: Loop, ctx: Dist, logger: "RunLogger", start: int) -> dict:
    """Steps ``start .. run.steps``: metrics averaged over ``run.log_every`` steps and all ranks, images,
    open-loop metrics (``eval/`` scalars, before the step's checkpoint, so a resume never skips one), checkpoints
    every ``run.checkpoint_every`` steps and at the end or on a stop request."""
    run = loop.run
    summary_path = Path(run.dir) / "summary.json"
    if start == run.steps and summary_path.exists():
        log.info("%s is already complete (%d steps)", run.dir, start)
        return json.loads(summary_path.read_text())
    t0, done = time.perf_counter(), start
    window: list[dict[str, float]] = []
    last: dict[str, float] = {}
    last_eval: dict[str, float] | None = None
    bar = tqdm(total=run.steps, initial=start, desc=loop.stage, unit="step", disable=not ctx.is_main)
    stopped = False
    with GracefulStop() as stop:
        for step in range(start, run.steps):
            window.append(loop.train_step(step))
            done = step + 1
            bar.update(1)
            if done % run.log_every == 0 or done == run.steps:
                last = mean_over_ranks({k: sum(m[k] for m in window) / len(window) for k in window[0]}, ctx)
                logger.scalars(done, last)
                bar.set_postfix(loss=f"{last['loss']:.4f}")
                window = []
            if ctx.is_main and loop.log_images is not None and run.image_every and done % run.image_every == 0:
                loop.log_images(done)
            if (ctx.is_main and loop.evaluate is not None and run.eval_every
                    and (done % run.eval_every == 0 or done == run.steps)):
                last_eval = loop.evaluate(done)
                logger.scalars(done, last_eval, prefix="eval")
            stopped = stop.agreed(ctx)
            if done % run.checkpoint_every == 0 or done == run.steps or stopped:
                loop.save(done, done % run.checkpoint_every == 0)
            if stopped:
                log.warning("stopped at step %d; run the same command again to resume", done)
                break
    bar.close()
    seconds = time.perf_counter() - t0
    extra = {} if last_eval is None else {"eval": last_eval}
    return {"stage": loop.stage, "steps": done, "target_steps": run.steps, "resumed_from": start,
            "interrupted": stopped, "world_size": ctx.world_size, "seconds": round(seconds, 2),
            "steps_per_second": round((done - start) / seconds, 3) if seconds > 0 and done > start else None,
            "final": last, **extra, "checkpoint": str(checkpoint_path(run.dir))}


def write_summary(run_dir: str | Path, summary: dict) -> None:
    write_json_atomic(Path(run_dir) / "summary.json", summary)


def load_train_config(cls: type, path: str, overrides: list[str]) -> Any:
    """A trainer YAML (``configs/train/*.yaml``) with ``key.sub=value`` overrides -> ``cls``."""
    return from_dict(cls, apply_overrides(load_yaml(path), overrides), Path(path).stem)


def config_keys_help(config_cls: type) -> str:
    """Every key of a stage config with its dataclass default, one per line (for ``--help``)."""
    import yaml

    def walk(node: Any, prefix: str) -> Iterator[str]:
        for key, value in node.items():
            if isinstance(value, dict) and value:
                yield from walk(value, f"{prefix}{key}.")
            else:
                flow = yaml.safe_dump(json.loads(json.dumps(value)), default_flow_style=True, width=10_000)
                yield f"  {prefix}{key}={flow.strip().removesuffix('...').strip()}"

    return "\n".join(walk(to_dict(config_cls()), ""))


def check_train_config(config: Any) -> None:
    """Input checks of a stage config before anything is built: the output folders, and that every task of
    ``data.tasks`` is known and has committed episodes under ``data.demos``. Raises :class:`InputError`."""
    from sam2act_ms.utils.cli import check_output_dir

    data, run = config.data, config.run
    check_output_dir(run.dir, "run.dir")
    check_output_dir(data.replay, "data.replay")
    check_positive(**{"data.starts_every": data.starts_every})
    if data.episodes_per_task is not None:
        check_positive(**{"data.episodes_per_task": data.episodes_per_task})
    if not data.tasks:
        raise InputError("data.tasks is empty; name at least one task, e.g. ReopenDrawer-v1")
    if run.device not in ("auto", "cpu", "cuda"):
        raise InputError(f"run.device must be auto, cpu or cuda, got {run.device!r}")
    for task in data.tasks:
        episodes = Path(data.demos) / task / "episodes"
        if episodes.is_dir() and any(p.suffixes == [".json"] for p in episodes.glob("seed_*.json")):
            continue
        import tasks  # noqa: F401  (registers the tasks and their demonstrators; only on this error path)
        from tasks.solvers.registry import registered_demonstrators

        known = registered_demonstrators()
        if task not in known:
            raise InputError(f"data.tasks: unknown task {task!r}; known tasks (those with a demonstrator): {known}")
        raise MissingInputError(f"data.demos={data.demos!r} holds no episodes of {task} (no {episodes}/seed_*.json); "
                                f"generate them with `python -m tasks.generate --task {task} --out {data.demos}`")


def cli(prog: str, doc: str, config_cls: type, train_fn: Callable[[Any], dict], argv: list[str] | None) -> int:
    """A stage's command line: the YAML and its overrides, checked (one line and exit status 2 for bad input,
    before any model or replay is built), then ``train_fn``."""
    from sam2act_ms.data.episode_file import CorruptEpisodeError
    from sam2act_ms.utils.cli import input_errors, make_parser

    parser = make_parser(prog, doc)
    keys = ("Config keys and their defaults (the YAML sets most of them; each can be given as key.sub=value after "
            f"it):\n{config_keys_help(config_cls)}")
    parser.epilog = f"{parser.epilog}\n\n{keys}" if parser.epilog else keys
    parser.add_argument("--config", required=True, help="trainer YAML (configs/train/*.yaml)")
    parser.add_argument("overrides", nargs="*", metavar="key.sub=value",
                        help="settings over the YAML, e.g. run.steps=50 (default: none)")
    args = parser.parse_args(argv)
    with input_errors(parser, CorruptEpisodeError):
        config = load_train_config(config_cls, args.config, args.overrides)
        check_train_config(config)
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
        summary = train_fn(config)
    loss = summary["final"].get("loss", float("nan"))
    if int(os.environ.get("RANK", "0")) == 0:
        print(f"{prog}: {summary['steps']}/{summary['target_steps']} steps in {summary['seconds']} s, "
              f"final loss {loss:.4f}; checkpoint {summary['checkpoint']}")
    return 130 if summary["interrupted"] else 0


# --------------------------------------------------------------------------------------------------- set-up
def open_replay(data: DataConfig, cameras: list[str], ctx: Dist):
    """Rank 0 builds (or reuses) the memory-mapped replay; then every rank opens the same files read-only."""
    from sam2act_ms.data.replay import KeyframeReplay, build_replay

    if not data.tasks:
        raise InputError("data.tasks is empty; name at least one task, e.g. ReopenDrawer-v1")
    if ctx.is_main:
        build_replay([Path(data.demos) / task for task in data.tasks], data.replay, cameras, data.starts_every,
                     data.episodes_per_task, progress=True)
    ctx.barrier()
    return KeyframeReplay(data.replay)


def rank_generators(seed: int, rank: int, step: int = 0) -> dict[str, torch.Generator]:
    """This rank's random streams: which samples to draw and how to augment them."""
    return {name: torch.Generator().manual_seed(seed * 1_000_003 + 7919 * rank + 104_729 * step + i)
            for i, name in enumerate(("sampler", "augment"))}


def resume_state(run_dir: str, config: Any, stage: str, steps: int, replay) -> dict | None:
    """The checkpoint to resume from (``<run_dir>/checkpoints/last.pt``), checked against this run's config and
    data (the replay's digest of its source episodes)."""
    path = checkpoint_path(run_dir)
    if not path.exists():
        return None
    state = load_checkpoint(path)
    if state["stage"] != stage:
        raise InputError(f"{path} is a {state['stage']} checkpoint; run.dir={run_dir!r} cannot resume {stage}")
    diffs = compare_configs(state["config"], config)
    if diffs:
        raise InputError(f"{path} was written with another config; use a new run.dir or the same settings. "
                         f"Differences: {'; '.join(diffs)}")
    if state["step"] > steps:
        raise InputError(f"{path} is at step {state['step']}, beyond run.steps={steps}")
    saved_digest = state.get("data", {}).get("replay_digest")
    if saved_digest != replay.record["digest"]:
        raise InputError(f"{path} was trained on other demos than {replay.path} now holds (replay digest "
                         f"{saved_digest} -> {replay.record['digest']}); use a new run.dir")
    return state


def resume_rng(state: dict, ctx: Dist, generators: dict[str, torch.Generator], seed: int) -> None:
    """Restore this rank's RNG from a checkpoint; a run with another process count reseeds from the step."""
    if len(state["rng"]) == ctx.world_size:
        restore_rng(state["rng"][ctx.rank], generators)
        return
    log.warning("checkpoint holds the RNG of %d processes, this run has %d: reseeding from step %d",
                len(state["rng"]), ctx.world_size, state["step"])
    for name, g in rank_generators(seed, ctx.rank, state["step"]).items():
        generators[name].set_state(g.get_state())
    torch.manual_seed(seed + ctx.rank + 104_729 * state["step"])


@dataclass
class Session:
    """What one stage's run resumes, checkpoints and reports together."""

    stage: str
    config: Any  # the stage config (with .run)
    model_config: Any
    model: nn.Module  # the module whose state_dict is checkpointed (not the DDP wrapper)
    optimizer: torch.optim.Optimizer
    scheduler: torch.optim.lr_scheduler.LambdaLR
    generators: dict[str, torch.Generator]
    replay: Any
    ctx: Dist

    def resume(self) -> int:
        """Load ``<run.dir>/checkpoints/last.pt`` when there is one -> the step to start from."""
        run = self.config.run
        state = resume_state(run.dir, self.config, self.stage, run.steps, self.replay)
        if state is None:
            return 0
        self.model.load_state_dict(state["model"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.scheduler.load_state_dict(state["scheduler"])
        resume_rng(state, self.ctx, self.generators, run.seed)
        log.info("resuming %s at step %d", run.dir, state["step"])
        return state["step"]

    def save(self, step: int, keep: bool) -> None:
        """Called on every rank: gathers every rank's RNG; rank 0 writes."""
        rng = all_ranks(capture_rng(self.generators), self.ctx)
        if self.ctx.is_main:
            save_checkpoint(self.config.run.dir, step, self.stage, self.config, self.model_config, self.model,
                            self.optimizer, self.scheduler, rng, keep, replay_info(self.replay))

    def train(self, start: int, train_step: Callable[[int], dict[str, float]], image_tag: str,
              image: Callable[[], torch.Tensor], extra: dict,
              evaluate: Callable[[int], dict[str, float]] | None = None) -> dict:
        """Run the shared loop from ``start`` -> the summary (``extra`` added), written by rank 0. ``evaluate``:
        rank 0's open-loop metrics (``offline_evaluator``)."""
        run = self.config.run
        logger = RunLogger(run.dir, self.ctx.is_main)
        if self.ctx.is_main:
            truncate_metrics(run.dir, start)
            (logger.run_dir / "config.yaml").write_text(config_yaml(self.config))
        loop = Loop(self.stage, run, train_step, self.save, lambda step: logger.image(step, image_tag, image()),
                    evaluate)
        summary = run_loop(loop, self.ctx, logger, start)
        summary.update(extra)
        if self.ctx.is_main:
            write_summary(run.dir, summary)
        logger.close()
        return summary


def replay_info(replay) -> dict:
    """What a policy trained on ``replay`` expects of its observations."""
    rgb = replay.transitions["obs", "sensor_data", replay.cameras[0], "rgb"]
    return {"cameras": replay.cameras, "image_size": int(rgb.shape[1]), "tasks": replay.env_ids,
            "instructions": replay.instructions, "replay_digest": replay.record["digest"]}


def check_eval_config(config: Any) -> None:
    """Input checks of the open-loop metric settings (``run.eval_every``, ``data.eval_demos``,
    ``data.eval_episodes``): raises :class:`InputError` / :class:`MissingInputError`; nothing is loaded."""
    run, data = config.run, config.data
    if run.eval_every < 0:
        raise InputError(f"run.eval_every must be >= 0 (0: never), got {run.eval_every}")
    if not run.eval_every:
        return
    if not data.eval_demos:
        raise InputError(f"run.eval_every={run.eval_every} needs data.eval_demos, a demos root of held-out episodes "
                         "of the same tasks (python -m tasks.generate --seed-start 1000000 --out data/demos_test)")
    if data.eval_episodes is not None:
        check_positive(**{"data.eval_episodes": data.eval_episodes})
    for task in data.tasks:
        episodes = Path(data.eval_demos) / task / "episodes"
        if not (episodes.is_dir() and any(episodes.glob("seed_*.json"))):
            raise MissingInputError(f"data.eval_demos={data.eval_demos!r} holds no episodes of {task} (no {episodes}/"
                                    f"seed_*.json); generate them with `python -m tasks.generate --task {task} "
                                    f"--seed-start 1000000 --out {data.eval_demos}`")


def offline_evaluator(policy: nn.Module, cameras: list[str], config: Any, ctx: Dist
                      ) -> Callable[[int], dict[str, float]] | None:
    """Rank 0's open-loop metrics (``eval.offline``) of ``policy`` (the SAM2ActPolicy in stage 1, the SAM2ActPlus in
    stage 2) on the held-out episodes of ``data.eval_demos`` for ``data.tasks``, as ``<task>/<metric>`` scalars;
    None when ``run.eval_every`` is 0 (and on the other ranks).

    The episodes are loaded once, here. Each evaluation runs in eval mode under ``torch.no_grad()`` and puts back the
    global RNG (CPU and CUDA), every submodule's train/eval mode and the policy's episode state (``reset()``), so a
    run trains the same with or without it, and resumes bit-identically."""
    check_eval_config(config)
    run, data = config.run, config.data
    if not run.eval_every or not ctx.is_main:
        return None
    from eval.offline import load_eval_episodes, offline_metrics, scalar_metrics

    episodes = load_eval_episodes(data.eval_demos, data.tasks, data.eval_episodes, cameras)
    log.info("open-loop metrics every %d steps on %d held-out episodes of %s", run.eval_every, len(episodes),
             data.eval_demos)

    def evaluate(step: int) -> dict[str, float]:
        cpu_rng = torch.get_rng_state()
        cuda_rng = torch.cuda.get_rng_state_all() if torch.cuda.is_available() else None
        modes = [(m, m.training) for m in policy.modules()]
        try:
            policy.eval()
            with torch.no_grad():
                result = offline_metrics(policy, episodes)
        finally:
            for module, training in modes:
                module.training = training
            policy.reset()
            torch.set_rng_state(cpu_rng)
            if cuda_rng is not None:
                torch.cuda.set_rng_state_all(cuda_rng)
        scalars = scalar_metrics(result)
        log.info("step %d open-loop: %s", step, ", ".join(f"{k} {v:.3g}" for k, v in scalars.items()
                                                           if k.endswith(("fine_cm_median", "memory_decision"))))
        return scalars

    return evaluate
