"""The trainer's small parts on their own: the learning-rate schedule, the picture tiling, the policy loaders'
stage check."""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from sam2act_ms.models.checkpoint import load_checkpoint
from sam2act_ms.utils.cli import InputError
from sam2act_ms.utils.image import tile
from trainer.config import OptimConfig
from trainer.optim import build_optimizer, restore_optimizer


@pytest.mark.parametrize("warmup, total", [(5, 20), (1, 10), (0, 7)])
def test_schedule_is_linear_warmup_then_cosine_to_the_floor(warmup, total):
    cfg = OptimConfig(name="adamw", lr_per_sample=1e-3, warmup_steps=warmup, min_lr_ratio=0.01)
    optimizer, scheduler = build_optimizer([torch.nn.Parameter(torch.zeros(2))], cfg, 4, total)
    seen = []
    for _ in range(total):
        seen.append(optimizer.param_groups[0]["lr"])
        optimizer.step()
        scheduler.step()
    lr = 4e-3
    w = max(0, min(warmup, total - 1))
    expected = [lr * (s + 1) / w if s < w else
                lr * (0.01 + 0.99 * 0.5 * (1 + math.cos(math.pi * (s - w) / max(1, total - w))))
                for s in range(total)]
    assert seen == pytest.approx(expected, rel=1e-9, abs=1e-15)
    assert seen[-1] > lr * 0.01 and max(seen) == pytest.approx(lr)


@pytest.mark.parametrize("warmup", [3, 0])  # a SequentialLR, a plain CosineAnnealingLR
def test_schedule_resumes_exactly_from_its_state(warmup):
    cfg = OptimConfig(name="adamw", lr_per_sample=1e-3, warmup_steps=warmup)
    param = torch.nn.Parameter(torch.zeros(2))
    optimizer, scheduler = build_optimizer([param], cfg, 1, 12)
    for _ in range(5):
        optimizer.step()
        scheduler.step()
    saved = scheduler.state_dict(), optimizer.state_dict()
    straight = []
    for _ in range(7):
        optimizer.step()
        scheduler.step()
        straight.append(optimizer.param_groups[0]["lr"])
    optimizer2, scheduler2 = build_optimizer([torch.nn.Parameter(torch.zeros(2))], cfg, 1, 12)
    restore_optimizer(optimizer2, scheduler2, saved[1], saved[0])
    resumed = []
    for _ in range(7):
        optimizer2.step()
        scheduler2.step()
        resumed.append(optimizer2.param_groups[0]["lr"])
    assert resumed == straight


def test_tile_lays_frames_out_row_major_and_fills_the_last_row():
    frames = [np.full((2, 3, 3), i, np.uint8) for i in range(5)]
    sheet = tile(frames, columns=2)
    assert sheet.shape == (6, 6, 3)
    assert [int(sheet[r * 2, c * 3, 0]) for r in range(3) for c in range(2)] == [0, 1, 2, 3, 4, 255]
    padded = tile(frames[:2], columns=2, padding=1, fill=7)
    assert padded.shape == (2, 7, 3) and (padded[:, 3] == 7).all() and (padded[:, :3] == 0).all()


def test_checkpoints_name_their_stage_and_format_and_others_are_refused(tmp_path):
    path = tmp_path / "fake.pt"
    torch.save({"format_version": 1, "stage": "stage2", "step": 1, "model": {}, "model_config": {}}, path)
    assert load_checkpoint(path)["stage"] == "stage2"
    torch.save({"format_version": 1, "stage": "stage3", "step": 1, "model": {}, "model_config": {}}, path)
    with pytest.raises(InputError, match="unknown stage 'stage3'"):
        load_checkpoint(path)
    for version in (None, 0, 2):
        torch.save({"format_version": version, "stage": "stage1", "step": 1, "model": {}, "model_config": {}}, path)
        with pytest.raises(InputError, match=rf"fake.pt is of format_version {version!r}; this code "
                                             r"reads 1: train it again with `python -m trainer.stage1`"):
            load_checkpoint(path)


def test_model_overrides_on_the_trainer_command_line_reach_the_network():
    from sam2act_ms.models.config import load_model_config
    from trainer.config import load_train_config
    from trainer.config import Stage1Config

    cfg = load_train_config(Stage1Config, "configs/train/stage1_cpu.yaml",
                            ["model.mvt.depth_joint=1", "run.steps=7", "model.heads.rotation_bins=36"])
    assert cfg.run.steps == 7 and cfg.model_overrides == ["mvt.depth_joint=1", "heads.rotation_bins=36"]
    model = load_model_config(cfg.model, cfg.model_overrides)
    assert model.mvt.depth_joint == 1 and model.heads.rotation_bins == 36
    with pytest.raises(InputError, match="depth_jiont"):
        load_model_config(cfg.model, ["mvt.depth_jiont=1"])


def test_a_config_extends_its_base_and_a_cycle_is_named(tmp_path):
    from sam2act_ms.models.sam2act_plus import load_plus_config
    from sam2act_ms.utils.config import load_yaml

    plus = load_plus_config("configs/model/sam2act_plus_cpu.yaml", ["memory.num_maskmem=5"])
    base = load_yaml("configs/model/sam2act_cpu.yaml")
    assert plus.mvt.depth_joint == base["mvt"]["depth_joint"] == 2 and plus.memory.num_maskmem == 5
    (tmp_path / "a.yaml").write_text("base: b.yaml\nx: 1\n")
    (tmp_path / "b.yaml").write_text("base: a.yaml\ny: 2\n")
    with pytest.raises(InputError, match="config base cycle"):
        load_yaml(tmp_path / "a.yaml")


@pytest.mark.parametrize("threads, load, warned", [(2, 1.6, True), (2, 0.3, False), (1, 1.6, False)])
def test_a_multithreaded_cpu_training_beside_another_job_is_warned_about(monkeypatch, caplog, threads, load, warned):
    """OpenMP's spin-wait makes a 2-thread step ~4x slower beside a busy core (docs/training.md): rank 0 says so when
    the load average shows another job as it starts."""
    import logging

    from trainer import distributed

    monkeypatch.setattr(distributed.os, "getloadavg", lambda: (load, load, load))
    monkeypatch.setattr(distributed.torch, "get_num_threads", lambda: threads)
    with caplog.at_level(logging.WARNING, logger="trainer.distributed"):
        ctx = distributed.init_distributed("cpu")
    assert ctx.device.type == "cpu" and ctx.world_size == 1
    said = [r.getMessage() for r in caplog.records if "OMP_NUM_THREADS=1" in r.getMessage()]
    assert bool(said) == warned, said
    if warned:
        assert f"{threads} intra-op threads" in said[0] and f"load average is {load}" in said[0]
