"""Stage-1 / stage-2 trainers on real MemoryBench demos with the CPU-scale network: learning, exact resume (also
past damaged checkpoints), graceful stop, two-process DDP, stage-2 freezing, and clear errors."""
from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
import re
import shutil
import signal
import socket
from pathlib import Path

import pytest
import torch
import torch.multiprocessing as mp

import trainer.batch
from sam2act_ms.data.replay_buffers import KeyframeReplay
import trainer.stage1_loop as stage1
import trainer.stage2_loop as stage2
from trainer.stage2_features import FrozenCoarseFeatures
from trainer.stage1 import main as stage1_command
from sam2act_ms.models.checkpoint import load_checkpoint
from sam2act_ms.utils.cli import InputError
from tests.checkpoint_damage import damage
from trainer.checkpoint import read_intact
from trainer.config import AugmentConfig, DataConfig, OptimConfig, RunConfig, load_train_config

REPO = Path(__file__).resolve().parents[1]
TASKS = ["ReopenDrawer-v1", "PutBlockBack-v1"]


def stage1_config(demos: Path, run_dir: Path, steps: int, **run) -> stage1.Stage1Config:
    return stage1.Stage1Config(
        model=str(REPO / "configs/model/sam2act_cpu.yaml"), batch_size=4,
        data=DataConfig(demos=str(demos), tasks=TASKS, replay=str(demos.parent / "replay_trainer"), starts_every=20),
        optim=OptimConfig(name="adamw", lr_per_sample=2.5e-4, warmup_steps=2),
        run=RunConfig(**{"dir": str(run_dir), "steps": steps, "log_every": 1, "image_every": 2,
                         "checkpoint_every": 2, "device": "cpu", **run}))


def stage2_config(demos: Path, init: Path, run_dir: Path, steps: int) -> stage2.Stage2Config:
    base = stage1_config(demos, run_dir, steps)
    return stage2.Stage2Config(model=str(REPO / "configs/model/sam2act_plus_cpu.yaml"), init=str(init), windows=1,
                               window=4, data=base.data,
                               optim=OptimConfig(name="adamw", lr_per_sample=2.5e-4, warmup_steps=1),
                               run=base.run)


def metrics(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]


def tensorboard_scalars(run_dir: Path, tag: str) -> list[tuple[int, float]]:
    """(step, value) of every ``tag`` event a tensorboard reader shows for the run, in the order it shows them."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(run_dir / "tensorboard")).Reload()
    return [(e.step, e.value) for e in events.Scalars(tag)]


def weights(run_dir: Path) -> dict[str, torch.Tensor]:
    return load_checkpoint(run_dir / "checkpoints/last.pt")["model"]


def on_call(n: int, action, real):
    """``real`` wrapped so that its ``n``-th call runs ``action()`` first (a crash, a Ctrl-C)."""
    calls = []

    def wrapped(*args, **kwargs):
        calls.append(1)
        if len(calls) == n:
            action()
        return real(*args, **kwargs)

    return wrapped


def ctrl_c() -> None:
    signal.raise_signal(signal.SIGINT)


@pytest.fixture
def interactive_sigint():
    """SIGINT as in a terminal (a background job, as CI may run us, starts with it ignored)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def crash() -> None:
    raise RuntimeError("simulated crash")


def assert_same_weights(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor]) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k


@pytest.fixture(scope="module")
def straight_run(memorybench_demos, tmp_path_factory):
    """4 uninterrupted stage-1 steps (at the process's thread count)."""
    run_dir = tmp_path_factory.mktemp("stage1") / "straight"
    summary = stage1.train(stage1_config(memorybench_demos, run_dir, 4))
    return run_dir, summary


@pytest.fixture(scope="module")
def straight_runs(memorybench_demos, tmp_path_factory):
    """threads -> the run dir of 4 uninterrupted stage-1 steps at that many intra-op threads (made once)."""
    made: dict[int, Path] = {}

    def at(threads: int) -> Path:
        if threads not in made:
            made[threads] = tmp_path_factory.mktemp(f"stage1_{threads}_threads") / "straight"
            stage1.train(stage1_config(memorybench_demos, made[threads], 4))
        return made[threads]

    return at


@pytest.fixture(params=[1, 2], ids=["1_thread", "2_threads"])
def threads(request):
    """Run the test with this many intra-op threads (``make test`` gives each pytest worker one): a resume must be
    bit-identical at any thread count, as long as the resumed run uses the same count as the uninterrupted one."""
    before = torch.get_num_threads()
    torch.set_num_threads(request.param)
    yield request.param
    torch.set_num_threads(before)


def test_stage1_writes_checkpoints_metrics_images_and_summary(straight_run):
    run_dir, summary = straight_run
    assert summary["steps"] == 4 and not summary["interrupted"] and summary["transitions"] > 20
    assert json.loads((run_dir / "summary.json").read_text())["steps"] == 4
    assert sorted(p.name for p in (run_dir / "checkpoints").iterdir()) == ["last.pt", "step_0000002.pt",
                                                                           "step_0000004.pt"]
    assert [m["step"] for m in metrics(run_dir)] == [1, 2, 3, 4]
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(run_dir / "tensorboard")).Reload()
    assert "train/coarse_heatmap" in events.Tags()["images"]
    assert sorted(p.name for p in (run_dir / "images").iterdir()) == ["train_coarse_heatmap_0000002.png",
                                                                      "train_coarse_heatmap_0000004.png"]
    assert {"train/loss", "train/coarse_heatmap", "train/rot_x", "train/lr"} <= set(events.Tags()["scalars"])


def test_run_resumed_after_a_crash_equals_an_uninterrupted_one(straight_runs, threads, memorybench_demos,
                                                              tmp_path, monkeypatch):
    straight = straight_runs(threads)
    real_batch = trainer.batch.model_batch
    monkeypatch.setattr(stage1, "model_batch", on_call(4, crash, real_batch))  # in step 4, step 3 logged
    resumed = tmp_path / "resumed"
    with pytest.raises(RuntimeError, match="simulated crash"):
        stage1.train(stage1_config(memorybench_demos, resumed, 4))
    assert load_checkpoint(resumed / "checkpoints/last.pt")["step"] == 2
    assert [m["step"] for m in metrics(resumed)] == [1, 2, 3]
    monkeypatch.setattr(stage1, "model_batch", real_batch)
    summary = stage1.train(stage1_config(memorybench_demos, resumed, 4))  # picks up last.pt at step 2
    assert summary["resumed_from"] == 2
    assert summary["seconds"] > summary["seconds_this_run"] > 0  # the wall time of steps 1-2 is carried over
    assert_same_weights(weights(resumed), weights(straight))
    assert metrics(resumed) == metrics(straight)  # the line of step 3, after the checkpoint, was dropped and redone
    assert tensorboard_scalars(resumed, "train/loss") == tensorboard_scalars(straight, "train/loss")


def test_killed_after_the_last_checkpoint_the_rerun_reports_the_runs_final_metrics(memorybench_demos, tmp_path):
    """Killed between the last checkpoint and summary.json, the same command again trains no step and still
    writes the summary the run would have had (its last logged loss), not an empty one."""
    run_dir = tmp_path / "killed_at_the_end"
    first = stage1.train(stage1_config(memorybench_demos, run_dir, 2))
    logged = metrics(run_dir)
    (run_dir / "summary.json").unlink()
    summary = stage1.train(stage1_config(memorybench_demos, run_dir, 2))
    assert summary["resumed_from"] == 2 and summary["steps"] == 2
    assert summary["final"] == first["final"] and summary["final"]["loss"] > 0
    assert json.loads((run_dir / "summary.json").read_text())["final"] == first["final"]
    assert metrics(run_dir) == logged


def test_stop_request_checkpoints_and_the_rerun_finishes_identically(straight_run, memorybench_demos, tmp_path,
                                                                     monkeypatch, interactive_sigint):
    straight, _ = straight_run
    real_batch = trainer.batch.model_batch
    monkeypatch.setattr(stage1, "model_batch", on_call(2, ctrl_c, real_batch))  # Ctrl-C in the second step
    run_dir = tmp_path / "stopped"
    summary = stage1.train(stage1_config(memorybench_demos, run_dir, 4))
    assert summary["interrupted"] and summary["steps"] == 2
    assert load_checkpoint(run_dir / "checkpoints/last.pt")["step"] == 2
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # handler restored
    monkeypatch.setattr(stage1, "model_batch", real_batch)
    stage1.train(stage1_config(memorybench_demos, run_dir, 4))
    assert_same_weights(weights(run_dir), weights(straight))


@pytest.mark.parametrize("optimizer, lr_per_sample", [  # LAMB (the paper's) in make test-slow: the same loop
    ("adamw", 2.5e-4), pytest.param("lamb", 2.5e-3, marks=pytest.mark.slow)])
def test_stage1_learns_the_demos(memorybench_demos, tmp_path, optimizer, lr_per_sample):
    cfg = stage1_config(memorybench_demos, tmp_path / "learn", 30, image_every=0)
    cfg = dataclasses.replace(cfg, augment=AugmentConfig(enabled=False),
                              optim=dataclasses.replace(cfg.optim, name=optimizer, lr_per_sample=lr_per_sample),
                              run=dataclasses.replace(cfg.run, log_every=5, checkpoint_every=30))
    stage1.train(cfg)
    losses = [m["train/loss"] for m in metrics(tmp_path / "learn")]
    assert losses[-1] < 0.75 * losses[0], losses


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ddp_worker(rank: int, world: int, port: int, cfg: stage1.Stage1Config, out: str) -> None:
    os.environ.update(RANK=str(rank), LOCAL_RANK=str(rank), WORLD_SIZE=str(world), MASTER_ADDR="127.0.0.1",
                      MASTER_PORT=str(port), OMP_NUM_THREADS="1")
    torch.set_num_threads(1)
    drawn, models = [], []
    real_buffer, real_wrap = KeyframeReplay.transition_buffer, stage1.wrap_ddp

    def recording_buffer(self, batch_size, generator, *args):
        buffer = real_buffer(self, batch_size, generator, *args)
        sample = buffer.sample

        def record():
            s = sample()
            drawn.append(s["index"].tolist())
            return s

        buffer.sample = record
        return buffer

    KeyframeReplay.transition_buffer = recording_buffer
    stage1.wrap_ddp = lambda module, ctx: models.append(real_wrap(module, ctx)) or models[-1]
    stage1.train(cfg)
    torch.save({"drawn": drawn, "model": models[0].module.policy.state_dict(),
                "ddp": type(models[0]).__name__}, f"{out}/rank{rank}.pt")


def test_two_process_ddp_keeps_ranks_in_sync_on_different_samples(memorybench_demos, tmp_path):
    cfg = stage1_config(memorybench_demos, tmp_path / "ddp", 2, image_every=0)
    mp.spawn(_ddp_worker, args=(2, _free_port(), cfg, str(tmp_path)), nprocs=2, join=True)
    ranks = [torch.load(tmp_path / f"rank{r}.pt", weights_only=False) for r in range(2)]
    assert ranks[0]["ddp"] == "DistributedDataParallel"
    assert all(len(step) == 2 for r in ranks for step in r["drawn"])  # global batch 4 = 2 per rank
    assert ranks[0]["drawn"] != ranks[1]["drawn"]  # each rank draws its own samples...
    assert_same_weights(ranks[0]["model"], ranks[1]["model"])  # ...and the all-reduced updates stay identical
    assert_same_weights(ranks[0]["model"], weights(tmp_path / "ddp"))  # rank 0 wrote the checkpoint
    assert json.loads((tmp_path / "ddp/summary.json").read_text())["world_size"] == 2


def test_stage2_trains_only_the_memory_and_coarse_upsampler_and_resumes(straight_runs, threads, memorybench_demos,
                                                                       tmp_path, monkeypatch, interactive_sigint):
    straight = straight_runs(threads)
    init = straight / "checkpoints/last.pt"
    summary = stage2.train(stage2_config(memorybench_demos, init, tmp_path / "s2", 3))
    assert summary["window"] == 4 and summary["steps"] == 3
    before, after = weights(straight), weights(tmp_path / "s2")
    changed = {k for k in before if not torch.equal(before[k], after[f"policy.{k}"])}
    assert changed and all(k.startswith("coarse.upsampler.") for k in changed), sorted(changed)[:5]
    assert any(k.startswith("memory.") for k in after)

    real_batch = trainer.batch.window_batch
    monkeypatch.setattr(stage2, "window_batch", on_call(2, ctrl_c, real_batch))
    assert stage2.train(stage2_config(memorybench_demos, init, tmp_path / "s2_resumed", 3))["steps"] == 2
    monkeypatch.setattr(stage2, "window_batch", real_batch)
    stage2.train(stage2_config(memorybench_demos, init, tmp_path / "s2_resumed", 3))
    assert_same_weights(weights(tmp_path / "s2_resumed"), after)
    assert metrics(tmp_path / "s2_resumed") == metrics(tmp_path / "s2")


def test_stage2_without_augmentation_reuses_each_transitions_frozen_features_and_trains_the_same(
        straight_run, memorybench_demos, tmp_path, monkeypatch):
    init = straight_run[0] / "checkpoints/last.pt"
    kept_cfg, full_cfg = (stage2_config(memorybench_demos, init, tmp_path / name, 4) for name in ("kept", "full"))
    for cfg in (kept_cfg, full_cfg):
        cfg.augment.enabled = False
    reused = []
    real_window = FrozenCoarseFeatures.window

    def counting_window(self, sample, num_windows):
        reused.append(sum(i in self._store for i in sample["index"].reshape(len(sample), -1)[:, 0].tolist()))
        return real_window(self, sample, num_windows)

    monkeypatch.setattr(FrozenCoarseFeatures, "window", counting_window)
    stage2.train(kept_cfg)
    assert len(reused) == 4 and reused[0] == 0 and sum(reused) > 0  # later windows drew transitions seen before
    monkeypatch.setattr(stage2, "FrozenCoarseFeatures", lambda *args, **kwargs: None)  # every step renders again
    stage2.train(full_cfg)
    assert_same_weights(weights(tmp_path / "kept"), weights(tmp_path / "full"))
    assert metrics(tmp_path / "kept") == metrics(tmp_path / "full")


def test_bad_settings_raise_clear_errors(straight_run, memorybench_demos, tmp_path):
    straight, _ = straight_run
    with pytest.raises(ValueError, match="batch_size=5 must be divisible"):
        from trainer.distributed import per_rank_batch
        per_rank_batch(5, 2)
    changed = stage1_config(memorybench_demos, straight, 4)
    changed = dataclasses.replace(changed, optim=dataclasses.replace(changed.optim, weight_decay=0.5))
    with pytest.raises(ValueError, match="optim.weight_decay: 0.0001 -> 0.5"):
        stage1.train(changed)
    with pytest.raises(FileNotFoundError, match="checkpoint not found"):
        stage2.train(stage2_config(memorybench_demos, tmp_path / "missing.pt", tmp_path / "s2", 1))
    mismatched = stage2_config(memorybench_demos, straight / "checkpoints/last.pt", tmp_path / "s2", 1)
    mismatched = dataclasses.replace(mismatched, model_overrides=["mvt.depth_joint=1"])
    with pytest.raises(ValueError, match="in sections \\['mvt'\\]"):
        stage2.train(mismatched)
    demos = tmp_path / "demos"  # the same config on demos that changed under the run
    shutil.copytree(memorybench_demos, demos)
    moved = stage1_config(demos, tmp_path / "moved", 2)
    moved = dataclasses.replace(moved, data=dataclasses.replace(moved.data, replay=str(tmp_path / "replay")))
    stage1.train(dataclasses.replace(moved, run=dataclasses.replace(moved.run, steps=1)))
    for path in (demos / "ReopenDrawer-v1/episodes").glob("seed_0000001.*"):
        path.unlink()
    with pytest.raises(ValueError, match="trained on other demos"):
        stage1.train(moved)
    yaml_path = tmp_path / "bad.yaml"
    yaml_path.write_text("batch_size: 8\nrun:\n  stepz: 3\n")
    with pytest.raises(ValueError, match="unknown config key\\(s\\) \\['stepz'\\]"):
        load_train_config(stage1.Stage1Config, str(yaml_path), [])


def test_an_ignored_sigint_stays_ignored_and_sigterm_still_stops():
    from trainer.distributed import GracefulStop

    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with GracefulStop() as stop:
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            signal.raise_signal(signal.SIGINT)
            assert not stop.requested
            signal.raise_signal(signal.SIGTERM)
            assert stop.requested
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)


def file_states(root: Path) -> dict[str, tuple[str, int]]:
    """Every file under ``root`` -> (its sha256, its mtime in ns)."""
    return {str(p.relative_to(root)): (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("how", ["truncated", "empty", "random", "flipped", "missing keys"])
def test_a_damaged_checkpoint_is_not_intact(straight_run, tmp_path, how):
    straight, _ = straight_run
    path = tmp_path / "last.pt"
    shutil.copyfile(straight / "checkpoints/last.pt", path)
    assert read_intact(path)["step"] == 4
    damage(path, how)
    with pytest.raises(InputError, match="last.pt (is not a complete checkpoint archive|is damaged: its record .* "
                                         "fails its CRC-32 check|lacks what a resume needs \\(missing "
                                         "\\['optimizer'\\]\\))"):
        read_intact(path)


def test_a_truncated_last_pt_resumes_from_the_newest_intact_step_file(straight_run, memorybench_demos, tmp_path,
                                                                     monkeypatch, interactive_sigint, caplog):
    straight, _ = straight_run
    real_batch = trainer.batch.model_batch
    monkeypatch.setattr(stage1, "model_batch", on_call(3, ctrl_c, real_batch))  # stopped after step 3
    run_dir = tmp_path / "damaged"
    assert stage1.train(stage1_config(memorybench_demos, run_dir, 4))["steps"] == 3
    monkeypatch.setattr(stage1, "model_batch", real_batch)
    checkpoints = run_dir / "checkpoints"
    assert sorted(p.name for p in checkpoints.iterdir()) == ["last.pt", "step_0000002.pt"]  # last.pt at step 3
    damage(checkpoints / "last.pt", "truncated")
    with caplog.at_level(logging.WARNING, logger="trainer.checkpoint"):
        summary = stage1.train(stage1_config(memorybench_demos, run_dir, 4))
    assert summary["resumed_from"] == 2 and summary["steps"] == 4
    [line] = [r.getMessage() for r in caplog.records if r.name == "trainer.checkpoint"]
    assert line.startswith(f"{checkpoints}/last.pt is not a complete checkpoint archive ("), line
    assert line.endswith(f"; resuming from {checkpoints}/step_0000002.pt (step 2), copied onto last.pt"), line
    assert_same_weights(weights(run_dir), weights(straight))  # steps 3 and 4 redone: bit-identical
    assert metrics(run_dir) == metrics(straight)

    caplog.clear()  # the run is done; a damaged last.pt is then restored from the step file of its last step
    damage(checkpoints / "last.pt", "flipped")  # it loads, but one weight is not what was saved
    with caplog.at_level(logging.WARNING, logger="trainer.checkpoint"):
        assert stage1.train(stage1_config(memorybench_demos, run_dir, 4))["resumed_from"] == 2  # its summary
    [line] = [r.getMessage() for r in caplog.records if r.name == "trainer.checkpoint"]
    assert re.search("last.pt is damaged: its record .* fails its CRC-32 check; resuming from .*step_0000004.pt "
                     "\\(step 4\\)", line), line
    assert (checkpoints / "last.pt").read_bytes() == (checkpoints / "step_0000004.pt").read_bytes()
    assert_same_weights(weights(run_dir), weights(straight))


def test_a_run_whose_checkpoints_are_all_damaged_is_refused_in_one_line_and_left_alone(straight_run, tmp_path,
                                                                                      capsys):
    straight, _ = straight_run
    run_dir = tmp_path / "all_damaged"
    shutil.copytree(straight, run_dir)
    for name, how in (("last.pt", "truncated"), ("step_0000004.pt", "empty"), ("step_0000002.pt", "random")):
        damage(run_dir / "checkpoints" / name, how)
    before = file_states(run_dir)
    with pytest.raises(SystemExit) as exit_info:
        stage1_command(["--config", str(run_dir / "config.yaml"), f"run.dir={run_dir}"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exit_info.value.code == 2 and len(err) == 1, err
    assert err[0].startswith(f"python -m trainer.stage1: error: cannot resume run.dir='{run_dir}': no intact "
                             "checkpoint"), err
    assert all(f"checkpoints/{name}" in err[0] for name in ("last.pt", "step_0000004.pt", "step_0000002.pt")), err
    assert f"delete {run_dir} to start over, or pass another run.dir" in err[0], err
    assert file_states(run_dir) == before  # nothing deleted, rewritten or added
