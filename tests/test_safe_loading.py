"""Loading a checkpoint never runs code from it: a pickle that would is refused with one line naming the file, and
the trainer's own checkpoints (model, optimizer, schedule, RNG) still load and resume under ``weights_only=True``."""
from __future__ import annotations

import json
import pickle
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pytest
import torch
from torch import nn

from sam2act_ms.models.checkpoint import load_checkpoint, load_policy
from sam2act_ms.utils.cli import InputError
from tests.checkpoint_damage import damage
from trainer.checkpoint import checkpoint_path, resume, save_checkpoint
from trainer.config import OptimConfig
from trainer.distributed import Dist, rank_generators
from trainer.optim import build_optimizer, clip_and_step
from trainer.config import Stage1Config


class WritesAFile:
    """Unpickled, it calls ``open(marker, "w")``: any code could run in its place."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return open, (self.marker, "w")


@pytest.fixture(params=["torch.save", "pickle"])
def malicious(request, tmp_path) -> tuple[Path, Path, Callable[[Path], object]]:
    """(a .pt that looks like a stage-1 checkpoint but holds the payload, the marker file its payload creates, an
    unsafe loader of its format that runs the payload)."""
    marker, path = tmp_path / "marker", tmp_path / "shared.pt"
    state = {"stage": "stage1", "step": 1, "model": {}, "model_config": {}, "payload": WritesAFile(marker)}
    if request.param == "torch.save":
        torch.save(state, path)
        return path, marker, lambda p: torch.load(p, weights_only=False)
    path.write_bytes(pickle.dumps(state, protocol=4))
    return path, marker, lambda p: pickle.loads(p.read_bytes())


def test_a_pickle_that_would_run_code_is_refused_and_runs_nothing(malicious, tmp_path, capsys):
    path, marker, unsafe_load = malicious
    for load in (load_checkpoint, load_policy):
        with pytest.raises(InputError, match="shared.pt is not a readable checkpoint: neither safetensors nor a "
                                             "sam2act-ms training checkpoint .*refused, nothing was run"):
            load(path)
    from eval.__main__ import main as eval_main
    from eval.publish import main as publish_main

    for main, argv in ((eval_main, ["tasks=ReopenDrawer-v1", f"out={tmp_path / 'eval'}"]),
                       (publish_main, [f"out={tmp_path / 'weights.safetensors'}"])):
        with pytest.raises(SystemExit) as exit_info:
            main([f"checkpoint={path}", *argv])
        err = capsys.readouterr().err.strip().splitlines()
        assert exit_info.value.code == 2 and len(err) == 1 and "shared.pt is not a readable checkpoint" in err[0], err
    assert not marker.exists()
    unsafe_load(path)  # what the file does to a loader that trusts it
    assert marker.exists()


@dataclass
class TinyNet:
    width: int = 8


class FakeReplay:
    """What ``save_checkpoint`` and ``resume`` read of a replay: one ReopenDrawer episode's commit record."""

    def __init__(self, root: Path):
        (root / "episodes").mkdir(parents=True)
        (root / "episodes/seed_0000000.json").write_text(json.dumps({"sam2act_ms": {"demonstrator_version": "v1"}}))
        self.path, self.cameras, self.env_ids, self.instructions = root, ["base_camera"], ["ReopenDrawer-v1"], ["go"]
        self.transitions = {("obs", "sensor_data", "base_camera", "rgb"): torch.zeros(1, 16, 16, 3, dtype=torch.uint8)}
        self.record = {"digest": "d", "tasks": [{"env_id": "ReopenDrawer-v1", "task_dir": str(root)}],
                       "episodes": [{"task": 0, "seed": 0}]}


def _trained(cfg: Stage1Config, steps: int) -> tuple[nn.Module, torch.optim.Optimizer, object, dict]:
    torch.manual_seed(0)
    model = nn.Sequential(nn.Linear(3, TinyNet.width), nn.Dropout(0.2), nn.Linear(TinyNet.width, 2))
    optimizer, scheduler = build_optimizer(model.parameters(), cfg.optim, cfg.batch_size, cfg.run.steps)
    generators = rank_generators(cfg.run.seed, 0)
    for _ in range(steps):
        x = torch.randn(4, 3, generator=generators["sampler"])
        clip_and_step(model(x).square().mean(), optimizer, scheduler, list(model.parameters()), 1.0)
    return model, optimizer, scheduler, generators


@pytest.mark.parametrize("optimizer", ["lamb", "adamw"])
def test_the_trainers_checkpoints_resume_under_weights_only(tmp_path, optimizer):
    cfg = Stage1Config(optim=OptimConfig(name=optimizer, warmup_steps=2))
    cfg.run.dir, cfg.run.steps = str(tmp_path / "run"), 6
    ctx, replay = Dist(0, 1, torch.device("cpu")), FakeReplay(tmp_path / "demos/ReopenDrawer-v1")
    model, opt, scheduler, generators = _trained(cfg, 3)
    save_checkpoint("stage1", 3, cfg, TinyNet(), model, opt, scheduler, generators, replay, ctx, 1.5)

    state = torch.load(checkpoint_path(cfg.run.dir), weights_only=True)  # no global beyond the defaults needed
    assert state["data"]["demonstrator_versions"] == {"ReopenDrawer-v1": ["v1"]}
    assert set(state["code"]) == {"commit", "dirty"}
    fresh, fresh_opt, fresh_scheduler, fresh_generators = _trained(cfg, 0)
    assert resume("stage1", cfg, fresh, fresh_opt, fresh_scheduler, fresh_generators, replay, ctx) == (3, 1.5)
    assert torch.equal(fresh_generators["sampler"].get_state(), generators["sampler"].get_state())
    x = torch.randn(4, 3)
    for m, o, s in ((model, opt, scheduler), (fresh, fresh_opt, fresh_scheduler)):  # the next step is the same
        torch.manual_seed(1)
        clip_and_step(m(x).square().mean(), o, s, list(m.parameters()), 1.0)
    assert all(torch.equal(a, b) for a, b in zip(model.state_dict().values(), fresh.state_dict().values()))


def test_a_flipped_byte_in_a_tensor_is_refused_by_every_loader(tmp_path):
    """``torch.load`` reads a tensor whose bytes changed on disk as a different weight; evaluation's loader (not
    only the trainer's resume) checks the archive's CRC-32s and refuses it with one line."""
    path = tmp_path / "policy.pt"
    torch.save({"format_version": 1, "stage": "stage1", "step": 1, "model": {"w": torch.arange(4096.0)},
                "model_config": {}}, path)
    assert load_checkpoint(path)["step"] == 1
    intact = path.read_bytes()
    damage(path, "flipped")
    assert not torch.equal(torch.load(path, weights_only=True)["model"]["w"], torch.arange(4096.0))  # it still loads
    with pytest.raises(InputError, match=r"policy.pt is damaged: its record .*data/0 fails its CRC-32 check"):
        load_checkpoint(path)
    path.write_bytes(intact)
    damage(path, "truncated")
    with pytest.raises(InputError, match="policy.pt is not a complete checkpoint archive"):
        load_policy(path)
