"""The training loop of stage 2 (``python -m trainer.stage2``, whose docstring says what it trains): ``train(config)``."""
from __future__ import annotations

import logging

import torch
from tensordict import TensorDict

from sam2act_ms.data.replay import demonstrator_versions
from sam2act_ms.geometry import project_to_views
from sam2act_ms.models.policy import eval_mode
from sam2act_ms.models.sam2act_plus import SAM2ActPlus, build_sam2act_plus, load_plus_config
from sam2act_ms.utils.cli import InputError
from sam2act_ms.utils.config import to_dict
from sam2act_ms.models.checkpoint import load_checkpoint
from trainer.batch import open_replay, window_batch
from trainer.checkpoint import resume, save_checkpoint
from trainer.config import Stage2Config, check_positive, config_differences
from trainer.distributed import (GracefulStop, close_distributed, init_distributed, per_rank_batch, rank_generators,
                                 wrap_ddp)
from trainer.evaluation import due, offline_evaluator
from trainer.optim import build_optimizer, clip_and_step
from trainer.run_log import RunLog, completed_summary, heatmap_picture
from trainer.stage2_features import FrozenCoarseFeatures

log = logging.getLogger("trainer.stage2")


def build_from_stage1(cfg: Stage2Config) -> SAM2ActPlus:
    """SAM2Act+ with the stage-1 weights in its SAM2Act part (and a fresh memory), frozen for stage 2."""
    plus_cfg = load_plus_config(cfg.model, cfg.model_overrides)
    state = load_checkpoint(cfg.init)
    if state["stage"] != "stage1":
        raise InputError(f"init={cfg.init!r} is a {state['stage']} checkpoint; stage 2 starts from a stage-1 one")
    ours = {k: v for k, v in to_dict(plus_cfg).items() if k != "memory"}
    diffs = sorted({d.split(".")[0] for d in config_differences(state["model_config"], ours)})
    if diffs:
        raise InputError(f"model={cfg.model!r} differs from the network in init={cfg.init!r} in sections {diffs}; "
                         "make the SAM2Act+ YAML's base the stage-1 model YAML")
    plus = build_sam2act_plus(plus_cfg)
    plus.policy.load_state_dict(state["model"])
    plus.freeze_for_stage2()
    return plus


def window_length(cfg: Stage2Config, plus: SAM2ActPlus) -> int:
    if cfg.window is not None:
        check_positive(window=cfg.window)
        return cfg.window
    lengths = {task: plus.memory.cfg.window_for(task) for task in cfg.data.tasks}
    if len(set(lengths.values())) > 1:
        log.info("tasks have different windows %s: every window has the smallest, %d", lengths,
                 min(lengths.values()))
    return min(lengths.values())


def memory_heatmap_image(plus: SAM2ActPlus, batch: TensorDict) -> torch.Tensor:
    """The first window's last step: coarse views with the memory-conditioned heatmap and the target pixel."""
    one = batch[:1]
    with eval_mode(plus), torch.no_grad():
        plus.bank.clear()
        for t in range(one.batch_size[1]):
            step = one[:, t]
            out = plus.forward_coarse(step)
        plus.bank.clear()
        images, _ = plus.policy.render_coarse(step)
        uv = project_to_views(plus.policy.target_cube(step)[:, None], plus.policy.cfg.render.img_size)[0, 0]
    return heatmap_picture(images[0], out.heatmap_logits[0], uv)


def train(cfg: Stage2Config) -> dict:
    """Run (or resume) stage 2 -> the run summary (also written to ``<run.dir>/summary.json``)."""
    run = cfg.run
    check_positive(windows=cfg.windows, steps=run.steps, log_every=run.log_every,
                   checkpoint_every=run.checkpoint_every)
    ctx = init_distributed(run.device)
    try:
        torch.manual_seed(run.seed)  # the same fresh memory weights on every rank
        plus = build_from_stage1(cfg).to(ctx.device).train()
        plus_cfg = plus.policy.cfg
        cameras = list(plus_cfg.render.cameras)
        window = window_length(cfg, plus)
        local_windows = per_rank_batch(cfg.windows, ctx.world_size, "windows")
        replay = open_replay(cfg.data, cameras, ctx)
        params = list(plus.stage2_parameters())
        optimizer, scheduler = build_optimizer(params, cfg.optim, cfg.windows * window, run.steps)
        generators = rank_generators(run.seed, ctx.rank)  # which windows this rank draws, how it augments them
        torch.manual_seed(run.seed + ctx.rank)
        start, seconds_before = resume("stage2", cfg, plus, optimizer, scheduler, generators, replay, ctx)
        if (done := completed_summary(run.dir, start, run.steps)) is not None:
            return done
        evaluate = offline_evaluator(plus, cameras, cfg, ctx)
        buffer = replay.window_buffer(window, local_windows, generators["sampler"])
        # Without augmentation a transition's coarse features never change: compute each once (stage2_features).
        kept = None if cfg.augment.enabled else FrozenCoarseFeatures(plus, replay.instructions, cfg.augment,
                                                                      ctx.device)
        model = wrap_ddp(plus, ctx)  # SAM2ActPlus.forward is forward_window
        record = RunLog("stage2", cfg, start, seconds_before, ctx)
        step, stopped = start, False
        with GracefulStop() as stop:
            for step in range(start + 1, run.steps + 1):  # step: the number of optimizer steps done after it
                sample = buffer.sample()
                if kept is None:
                    batch = window_batch(sample, local_windows, replay.instructions, plus.policy.instructions,
                                         plus_cfg, cfg.augment, generators["augment"], ctx.device)
                    loss, metrics = model(batch)
                else:
                    loss, metrics = model(*kept.window(sample, local_windows))
                metrics["grad_norm"] = clip_and_step(loss, optimizer, scheduler, params, cfg.optim.grad_clip)
                metrics["lr"] = scheduler.get_last_lr()[0]
                record.train_step(step, metrics)
                if ctx.is_main and due(step, run.image_every, -1):
                    if kept is not None:  # the picture renders the views: it needs the whole batch
                        batch = window_batch(sample, local_windows, replay.instructions, plus.policy.instructions,
                                             plus_cfg, cfg.augment, generators["augment"], ctx.device)
                    record.image(step, "train/memory_heatmap", memory_heatmap_image(plus, batch))
                if evaluate is not None and due(step, run.eval_every, run.steps):
                    record.scalars(step, evaluate(step), "eval")  # before the checkpoint: a resume never skips one
                stopped = stop.agreed(ctx)
                if due(step, run.checkpoint_every, run.steps) or stopped:
                    save_checkpoint("stage2", step, cfg, plus_cfg, plus, optimizer, scheduler, generators, replay,
                                    ctx, record.train_seconds())
                if stopped:
                    log.warning("stopped at step %d; run the same command again to resume", step)
                    break
        return record.finish(step, stopped, {"windows": cfg.windows, "window": window, "init": cfg.init,
                                             "chains": len(replay.chain_lengths()), "tasks": replay.env_ids,
                                             "demonstrator_versions": demonstrator_versions(replay.record)})
    finally:
        close_distributed()
