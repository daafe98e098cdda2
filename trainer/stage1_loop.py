"""The training loop of stage 1 (``python -m trainer.stage1``, whose docstring says what it trains): ``train(config)``."""
from __future__ import annotations

import logging

import torch
from tensordict import TensorDict
from torch import nn

from sam2act_ms.data.replay import demonstrator_versions
from sam2act_ms.geometry import project_to_views
from sam2act_ms.models.config import load_model_config
from sam2act_ms.models.policy import SAM2ActPolicy, build_policy, eval_mode
from trainer.batch import model_batch, open_replay
from trainer.checkpoint import resume, save_checkpoint
from trainer.config import Stage1Config, check_positive
from trainer.distributed import (GracefulStop, close_distributed, init_distributed, per_rank_batch, rank_generators,
                                 wrap_ddp)
from trainer.evaluation import due, offline_evaluator
from trainer.optim import build_optimizer, clip_and_step
from trainer.run_log import RunLog, completed_summary, heatmap_picture

logger = logging.getLogger("trainer.stage1")


class PolicyLoss(nn.Module):
    """``policy.compute_loss`` as a module's forward, so DistributedDataParallel can wrap it."""

    def __init__(self, policy: SAM2ActPolicy):
        super().__init__()
        self.policy = policy

    def forward(self, batch: TensorDict) -> tuple[torch.Tensor, dict[str, float]]:
        return self.policy.compute_loss(batch)


def heatmap_image(policy: SAM2ActPolicy, batch: TensorDict) -> torch.Tensor:
    """The first sample's coarse views with the predicted heatmap (red) and the target pixel (green)."""
    one = batch[:1]
    with eval_mode(policy), torch.no_grad():
        images, _ = policy.render_coarse(one)
        logits = policy(one, use_targets=True)["coarse_logits"]
        uv = project_to_views(policy.target_cube(one)[:, None], policy.cfg.render.img_size)[0, 0]
    return heatmap_picture(images[0], logits[0], uv)


def train(cfg: Stage1Config) -> dict:
    """Run (or resume) stage 1 -> the run summary (also written to ``<run.dir>/summary.json``)."""
    run = cfg.run
    check_positive(batch_size=cfg.batch_size, steps=run.steps, log_every=run.log_every,
                   checkpoint_every=run.checkpoint_every)
    ctx = init_distributed(run.device)
    try:
        model_cfg = load_model_config(cfg.model, cfg.model_overrides)
        cameras = list(model_cfg.render.cameras)
        replay = open_replay(cfg.data, cameras, ctx)
        torch.manual_seed(run.seed)  # the same initial weights on every rank
        policy = build_policy(model_cfg).to(ctx.device).train()
        params = [p for p in policy.parameters() if p.requires_grad]
        optimizer, scheduler = build_optimizer(params, cfg.optim, cfg.batch_size, run.steps)
        generators = rank_generators(run.seed, ctx.rank)  # which samples this rank draws, how it augments them
        torch.manual_seed(run.seed + ctx.rank)  # this rank's dropout and fine-view noise
        start, seconds_before = resume("stage1", cfg, policy, optimizer, scheduler, generators, replay, ctx)
        if (done := completed_summary(run.dir, start, run.steps)) is not None:
            return done
        evaluate = offline_evaluator(policy, cameras, cfg, ctx)
        buffer = replay.transition_buffer(per_rank_batch(cfg.batch_size, ctx.world_size), generators["sampler"],
                                          cfg.data.chain_fraction, cfg.data.task_uniform)
        model = wrap_ddp(PolicyLoss(policy), ctx)
        record = RunLog("stage1", cfg, start, seconds_before, ctx)
        step, stopped = start, False
        with GracefulStop() as stop:
            for step in range(start + 1, run.steps + 1):  # step: the number of optimizer steps done after it
                batch = model_batch(buffer.sample(), replay.instructions, policy.instructions, model_cfg,
                                    cfg.augment, generators["augment"], ctx.device)
                loss, metrics = model(batch)
                metrics["grad_norm"] = clip_and_step(loss, optimizer, scheduler, params, cfg.optim.grad_clip)
                metrics["lr"] = scheduler.get_last_lr()[0]
                record.train_step(step, metrics)
                if ctx.is_main and due(step, run.image_every, -1):
                    record.image(step, "train/coarse_heatmap", heatmap_image(policy, batch))
                if evaluate is not None and due(step, run.eval_every, run.steps):
                    record.scalars(step, evaluate(step), "eval")  # before the checkpoint: a resume never skips one
                stopped = stop.agreed(ctx)
                if due(step, run.checkpoint_every, run.steps) or stopped:
                    save_checkpoint("stage1", step, cfg, model_cfg, policy, optimizer, scheduler, generators,
                                    replay, ctx, record.train_seconds())
                if stopped:
                    logger.warning("stopped at step %d; run the same command again to resume", step)
                    break
        return record.finish(step, stopped, {"batch_size": cfg.batch_size, "transitions": len(replay),
                                             "tasks": replay.env_ids,
                                             "demonstrator_versions": demonstrator_versions(replay.record)})
    finally:
        close_distributed()
