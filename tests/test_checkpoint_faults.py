"""The checkpoint writer and resume under faults, on a tiny network (no demos, well under a second): a kill between
the step file and ``last.pt`` loses no step file, a missing ``last.pt`` beside step files is resumed from the
newest of them, and unfinished atomic writes are never read. The trainers' own runs with damaged checkpoints:
tests/test_trainer.py; commands killed at random: tests/test_faults.py (slow)."""
from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import pytest
import torch
from torch import nn

import trainer.checkpoint as checkpoint
from trainer.checkpoint import checkpoint_path, read_intact, resume, save_checkpoint, step_checkpoints
from trainer.config import OptimConfig
from trainer.distributed import Dist, rank_generators
from trainer.optim import build_optimizer, clip_and_step
from trainer.config import Stage1Config

CTX = Dist(0, 1, torch.device("cpu"))


@dataclass
class TinyNet:
    """The model config a checkpoint records."""

    width: int = 4


class TinyReplay:
    """What ``save_checkpoint`` and ``resume`` read of a replay."""

    def __init__(self, root: Path):
        self.path, self.cameras, self.env_ids, self.instructions = root, ["front"], ["ReopenDrawer-v1"], ["go"]
        self.transitions = {("obs", "sensor_data", "front", "rgb"): torch.zeros(1, 8, 8, 3, dtype=torch.uint8)}
        self.record = {"digest": "tiny", "tasks": [], "episodes": []}


class Run:
    """A tiny training run: a linear network, its optimizer, schedule and generators, stepped and checkpointed as
    the trainers do (``checkpoint_every`` 2)."""

    def __init__(self, root: Path):
        self.cfg = Stage1Config(optim=OptimConfig(name="adamw", warmup_steps=1))
        self.cfg.run.dir, self.cfg.run.steps, self.cfg.run.checkpoint_every = str(root / "run"), 6, 2
        self.replay = TinyReplay(root)
        torch.manual_seed(0)
        self.model = nn.Linear(3, TinyNet.width)
        self.optimizer, self.scheduler = build_optimizer(self.model.parameters(), self.cfg.optim,
                                                         self.cfg.batch_size, self.cfg.run.steps)
        self.generators = rank_generators(self.cfg.run.seed, 0)

    def step_and_save(self, step: int) -> None:
        x = torch.randn(2, 3, generator=self.generators["sampler"])
        clip_and_step(self.model(x).square().mean(), self.optimizer, self.scheduler, list(self.model.parameters()),
                      None)
        save_checkpoint("stage1", step, self.cfg, TinyNet(), self.model, self.optimizer, self.scheduler,
                        self.generators, self.replay, CTX, float(step))

    def resume(self) -> int:
        return resume("stage1", self.cfg, self.model, self.optimizer, self.scheduler, self.generators, self.replay,
                      CTX)[0]


def test_a_kill_between_the_step_file_and_last_pt_loses_no_step_file(tmp_path, monkeypatch):
    run = Run(tmp_path)
    for step in (1, 2, 3):
        run.step_and_save(step)
    real_copy = checkpoint.shutil.copyfile

    def killed(*args):
        raise KeyboardInterrupt  # stands for a SIGKILL after the step file's rename, before last.pt's

    monkeypatch.setattr(checkpoint.shutil, "copyfile", killed)
    with pytest.raises(KeyboardInterrupt):
        run.step_and_save(4)
    monkeypatch.setattr(checkpoint.shutil, "copyfile", real_copy)
    names = sorted(p.name for p in Path(run.cfg.run.dir, "checkpoints").iterdir())
    assert names == ["last.pt", "step_0000002.pt", "step_0000004.pt"]  # no unfinished .last.pt.*.tmp left either
    assert read_intact(checkpoint_path(run.cfg.run.dir))["step"] == 3

    again = Run(tmp_path)
    assert again.resume() == 3  # last.pt: step 4 is redone, and both its files written
    again.step_and_save(4)
    assert read_intact(checkpoint_path(run.cfg.run.dir))["step"] == 4
    assert checkpoint_path(run.cfg.run.dir).read_bytes() == checkpoint_path(run.cfg.run.dir, 4).read_bytes()


def test_a_missing_last_pt_resumes_from_the_newest_step_file_and_ignores_unfinished_writes(tmp_path, caplog):
    run = Run(tmp_path)
    for step in (1, 2, 3, 4):
        run.step_and_save(step)
    checkpoints = Path(run.cfg.run.dir, "checkpoints")
    checkpoint_path(run.cfg.run.dir).unlink()
    for name in (".last.pt.abc123.tmp", ".step_0000006.pt.def456.tmp"):  # what a kill in torch.save leaves
        (checkpoints / name).write_bytes(b"PK\x03\x04 half a zip")
    assert [p.name for p in step_checkpoints(run.cfg.run.dir)] == ["step_0000004.pt", "step_0000002.pt"]
    again = Run(tmp_path)
    with caplog.at_level(logging.WARNING, logger="trainer.checkpoint"):
        assert again.resume() == 4
    assert [r.getMessage() for r in caplog.records if r.name == "trainer.checkpoint"] == [
        f"{checkpoints}/last.pt is missing; resuming from {checkpoints}/step_0000004.pt (step 4), copied onto last.pt"]
    assert checkpoint_path(run.cfg.run.dir).read_bytes() == checkpoint_path(run.cfg.run.dir, 4).read_bytes()
    for a, b in zip(again.model.state_dict().values(), run.model.state_dict().values()):
        assert torch.equal(a, b)
