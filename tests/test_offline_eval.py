"""Open-loop (teacher-forced) metrics: exact predictions score perfectly, a constant one scores the memory decision
at chance, `python -m eval.offline` writes its report and names bad input, and the trainers log `eval/` scalars
every run.eval_every steps without changing training (also across a crash and resume)."""
from __future__ import annotations

import copy
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import torch

import eval.offline as offline
import trainer.batch
import trainer.stage1_loop as stage1
from eval.held_out_demos import load_eval_episodes
from eval.open_loop import NO_DECISION, offline_metrics, scalar_metrics
from sam2act_ms.models.protocol import KeyframePrediction
from sam2act_ms.models.checkpoint import load_checkpoint
from trainer.config import DataConfig, OptimConfig, RunConfig

REPO = Path(__file__).resolve().parents[1]
TASKS = ["ReopenDrawer-v1", "PutBlockBack-v1"]


def as_variation(episode, j: int):
    """A copy of ``episode`` recorded in variation ``j``: its variation-dependent labels moved by the anchors."""
    anchors = np.asarray(episode.meta["variation_anchors"], np.float64)
    shift = anchors[j] - anchors[int(episode.meta["variation"])]
    kf = copy.copy(episode.keyframes)
    kf.tcp_pose = kf.tcp_pose.copy()
    kf.tcp_pose[np.asarray(kf.memory_decision, bool), :3] += shift
    return dataclasses.replace(episode, keyframes=kf, meta={**episode.meta, "variation": j})


class Memoryless:
    """The memory part of ``KeyframePolicy`` for a policy without one; no config."""

    cfg = None
    has_memory = False

    def clear_memory(self) -> None:
        pass


class Oracle(Memoryless):
    """Predicts each step's label exactly (coarse and fine), episode after episode in the order evaluated."""

    def __init__(self, episodes):
        self.queue = list(episodes)
        self.resets = 0

    def reset(self, seed: int = 0) -> None:
        assert self.queue == [] or seed == self.queue[0].seed  # each episode is reset with its own seed
        self.resets += 1
        self.episode = self.queue.pop(0) if self.queue else None
        self.k = 0

    def predict_keyframe(self, obs, instruction):
        assert obs["agent"]["qpos"].shape[0] == 1 and instruction == self.episode.meta["instruction"]
        assert torch.is_tensor(obs["sensor_data"]["front"]["rgb"]) and obs["sensor_data"]["front"]["rgb"].ndim == 4
        kf, k = self.episode.keyframes, self.k
        self.k += 1
        pose = torch.from_numpy(kf.tcp_pose[k:k + 1]).float()
        return KeyframePrediction(pose[:, :3], pose[:, 3:], torch.tensor([bool(kf.gripper_open[k])]),
                                  torch.tensor([bool(kf.ignore_collision[k])]), pose[:, :3].clone())


class RememberingOracle(Oracle):
    """The Oracle with a memory: a memory decision made with an empty memory goes to the next variation's target
    (the scene alone does not tell it), every other step is exact."""

    has_memory = True

    def __init__(self, episodes):
        super().__init__(episodes)
        self.memories = 0

    def reset(self, seed: int = 0) -> None:
        super().reset(seed)
        self.clear_memory()

    def clear_memory(self) -> None:
        self.memories = 0

    def predict_keyframe(self, obs, instruction):
        k = self.k
        prediction = super().predict_keyframe(obs, instruction)
        if self.episode.keyframes.memory_decision[k] and self.memories == 0:
            anchors = np.asarray(self.episode.meta["variation_anchors"])
            v = int(self.episode.meta["variation"])
            shift = torch.tensor(anchors[(v + 1) % len(anchors)] - anchors[v], dtype=torch.float32)
            prediction = dataclasses.replace(prediction, position=prediction.position + shift)
        self.memories += 1
        return prediction


class Constant(Memoryless):
    """Always the same point and pose, and no coarse point (NaN)."""

    def __init__(self, point):
        self.point = torch.tensor([point], dtype=torch.float32)

    def reset(self, seed: int = 0) -> None:
        pass

    def predict_keyframe(self, obs, instruction):
        return KeyframePrediction(self.point, torch.tensor([[0.0, 1.0, 0.0, 0.0]]), torch.tensor([True]),
                                  torch.tensor([False]), torch.full((1, 3), float("nan")))


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """The CPU-scale network at batch 1 gains nothing from a second thread, and loses much on a shared machine."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def episodes(memorybench_demos):
    return load_eval_episodes(memorybench_demos, TASKS)


def test_exact_predictions_score_perfectly(episodes):
    marked = list(episodes)  # MemoryBench demos record their memory_decision keyframes and variation_anchors
    oracle = Oracle(marked)
    result = offline_metrics(oracle, marked)
    assert oracle.resets == len(marked) + 1  # one per episode, and left reset
    assert list(result["tasks"]) == TASKS
    for task, r in result["tasks"].items():
        task_episodes = [e for e in marked if e.trajectory.env_id == task]
        assert r["episodes"] == len(task_episodes) and r["seeds"] == [e.seed for e in task_episodes]
        o = r["overall"]
        assert o["count"] == sum(len(e.keyframes) for e in task_episodes)
        for branch in ("coarse_cm", "fine_cm"):
            assert o[branch]["median"] < 1e-4 and o[branch]["within_1cm"] == 1.0
        assert o["rotation_deg"]["median"] < 0.1
        assert o["gripper_acc"] == 1.0 and o["collision_acc"] == 1.0
        m = r["memory_decision"]
        expected = sum(int(e.keyframes.memory_decision.any()) for e in task_episodes)  # the first decision of each
        assert m["accuracy"] == 1.0 and m["count"] == expected > 0 and m["reason"] is None
        assert m["chance"] == pytest.approx(1 / len(task_episodes[0].meta["variation_anchors"]), abs=1e-4)
        assert [row["index"] for row in r["per_keyframe"]] == list(range(max(len(e.keyframes) for e in
                                                                            task_episodes)))
        assert all(row["fine_cm"]["within_1cm"] == 1.0 for row in r["per_keyframe"])
    scalars = scalar_metrics(result)
    assert scalars["ReopenDrawer-v1/within_2cm"] == 1.0 and scalars["PutBlockBack-v1/memory_decision"] == 1.0


def test_a_constant_prediction_decides_at_chance_over_balanced_variations(episodes):
    balanced = []
    for episode in episodes:
        v = len(episode.meta["variation_anchors"])
        balanced += [as_variation(episode, j) for j in range(v)]
    result = offline_metrics(Constant([0.031, -0.047, 0.213]), balanced)
    for task, r in result["tasks"].items():
        m = r["memory_decision"]
        v = len(next(e for e in balanced if e.trajectory.env_id == task).meta["variation_anchors"])
        assert m["count"] > 0 and m["count"] % v == 0
        assert m["accuracy"] == pytest.approx(1 / v, abs=1e-4) and m["chance"] == pytest.approx(1 / v, abs=1e-4)
        assert r["overall"]["coarse_cm"] is None  # a policy without a coarse point reports no coarse_cm
        assert r["overall"]["fine_cm"]["median"] > 1.0


def test_an_episode_marking_a_decision_without_its_anchors_is_refused(episodes):
    broken = copy.copy(episodes[0])
    broken.meta = {k: v for k, v in broken.meta.items() if k != "variation_anchors"}
    with pytest.raises(ValueError, match="records no meta variation_anchors; regenerate the demos"):
        offline_metrics(Oracle([broken]), [broken])


def test_clearing_the_memory_at_the_decision_tells_memory_from_scene(episodes):
    marked = list(episodes)
    kept = offline_metrics(RememberingOracle(marked), marked)["tasks"]
    cleared = offline_metrics(RememberingOracle(marked), marked, clear_memory_at_decision=True)["tasks"]
    for task in TASKS:
        assert kept[task]["memory_decision"]["accuracy"] == 1.0
        assert cleared[task]["memory_decision"]["accuracy"] == 0.0 and cleared[task]["memory_decision"]["count"] > 0
        assert cleared[task]["per_keyframe"][0]["fine_cm"]["median"] == 0.0  # the steps before it are untouched
    with pytest.raises(ValueError, match="Oracle has no memory bank"):
        offline_metrics(Oracle(marked), marked, clear_memory_at_decision=True)


def test_a_task_without_memory_decisions_reports_none(episodes):
    """A task with no memory decision (The Colosseum's) records all-False flags and no anchors: no accuracy, the
    reason said, and no memory_decision scalar."""
    plain = copy.copy(episodes[0])
    plain.keyframes = copy.copy(plain.keyframes)
    plain.keyframes.memory_decision = np.zeros(len(plain.keyframes), bool)
    plain.meta = {k: v for k, v in plain.meta.items() if k != "variation_anchors"}
    m = offline_metrics(Oracle([plain]), [plain])["tasks"][plain.trajectory.env_id]["memory_decision"]
    assert m["accuracy"] is None and m["count"] == 0 and m["episodes"] == 0 and m["reason"] == NO_DECISION
    assert "memory_decision" not in scalar_metrics({"tasks": {"t": {"overall": {
        "gripper_acc": 1.0, "collision_acc": 1.0, "fine_cm": None, "coarse_cm": None, "rotation_deg": None},
        "memory_decision": m}}})


# --------------------------------------------------------------------------------------------------- trainer
def stage1_config(demos: Path, run_dir: Path, steps: int, eval_every: int) -> stage1.Stage1Config:
    return stage1.Stage1Config(
        model=str(REPO / "configs/model/sam2act_cpu.yaml"), batch_size=2,
        data=DataConfig(demos=str(demos), tasks=TASKS, replay=str(run_dir.parent / "replay"), starts_every=20,
                        eval_demos=str(demos) if eval_every else None, eval_episodes=1),
        optim=OptimConfig(lr_per_sample=2.5e-4, warmup_steps=1),
        run=RunConfig(dir=str(run_dir), steps=steps, log_every=1, image_every=0, checkpoint_every=1,
                      eval_every=eval_every, device="cpu"))


def lines(run_dir: Path, prefix: str) -> list[dict]:
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    return [r for r in rows if any(k.startswith(prefix) for k in r if k != "step")]


@pytest.fixture(scope="module")
def eval_run(memorybench_demos, tmp_path_factory):
    """2 stage-1 steps with the open-loop metrics after each."""
    run_dir = tmp_path_factory.mktemp("offline") / "with_eval"
    stage1.train(stage1_config(memorybench_demos, run_dir, 2, eval_every=1))
    return run_dir


def test_training_logs_eval_scalars_and_trains_as_without_them(eval_run, memorybench_demos, tmp_path, monkeypatch):
    evals = lines(eval_run, "eval/")
    assert [r["step"] for r in evals] == [1, 2]
    keys = {"fine_cm_median", "within_2cm", "gripper_acc", "coarse_cm_median", "rotation_deg_median"}
    keys.add("memory_decision")
    for task in TASKS:
        assert {f"eval/{task}/{k}" for k in keys} <= set(evals[0])
    assert 0.0 <= evals[-1]["eval/ReopenDrawer-v1/within_2cm"] <= 1.0
    assert json.loads((eval_run / "summary.json").read_text())["eval"] == {k.removeprefix("eval/"): v for k, v in
                                                                          evals[-1].items() if k != "step"}
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags = EventAccumulator(str(eval_run / "tensorboard")).Reload().Tags()["scalars"]
    assert "eval/PutBlockBack-v1/fine_cm_median" in tags

    plain = tmp_path / "plain"
    stage1.train(stage1_config(memorybench_demos, plain, 2, eval_every=0))
    assert lines(plain, "eval/") == [] and lines(plain, "train/") == lines(eval_run, "train/")
    a, b = load_checkpoint(plain / "checkpoints/last.pt")["model"], load_checkpoint(eval_run / "checkpoints/last.pt")
    assert all(torch.equal(a[k], b["model"][k]) for k in a)

    resumed = tmp_path / "resumed"  # a crash in step 2, after step 1's metrics and checkpoint, then a resume
    real_batch = trainer.batch.model_batch
    calls = []

    def crash_in_step_2(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("simulated crash")
        return real_batch(*args, **kwargs)

    monkeypatch.setattr(stage1, "model_batch", crash_in_step_2)
    with pytest.raises(RuntimeError, match="simulated crash"):
        stage1.train(stage1_config(memorybench_demos, resumed, 2, eval_every=1))
    monkeypatch.setattr(stage1, "model_batch", real_batch)
    stage1.train(stage1_config(memorybench_demos, resumed, 2, eval_every=1))
    assert (resumed / "metrics.jsonl").read_text() == (eval_run / "metrics.jsonl").read_text()
    c = load_checkpoint(resumed / "checkpoints/last.pt")["model"]
    assert all(torch.equal(c[k], b["model"][k]) for k in c)


def test_stage2_evaluates_the_sam2act_plus(eval_run, memorybench_demos, tmp_path):
    import trainer.stage2_loop as stage2

    base = stage1_config(memorybench_demos, tmp_path / "s2", 1, eval_every=1)
    data = dataclasses.replace(base.data, replay=str(eval_run.parent / "replay"))
    stage2.train(stage2.Stage2Config(model=str(REPO / "configs/model/sam2act_plus_cpu.yaml"),
                                     init=str(eval_run / "checkpoints/last.pt"), window=2, data=data,
                                     optim=OptimConfig(warmup_steps=1), run=base.run))
    evals = lines(tmp_path / "s2", "eval/")
    assert [r["step"] for r in evals] == [1] and "eval/ReopenDrawer-v1/fine_cm_median" in evals[0]
    from trainer.distributed import Dist
    from trainer.evaluation import offline_evaluator

    cpu = Dist(0, 1, torch.device("cpu"))
    with pytest.raises(ValueError, match="run.eval_every=1 needs data.eval_demos"):
        offline_evaluator(None, [], dataclasses.replace(base, data=dataclasses.replace(base.data, eval_demos=None)),
                          cpu)
    with pytest.raises(FileNotFoundError, match="holds no episodes of RearrangeBlock-v1"):
        offline_evaluator(None, [], dataclasses.replace(base, data=dataclasses.replace(
            base.data, tasks=["RearrangeBlock-v1"])), cpu)


# --------------------------------------------------------------------------------------------------- CLI
def test_cli_writes_the_report_and_names_bad_input(eval_run, memorybench_demos, tmp_path, capsys):
    out = tmp_path / "offline"
    checkpoint = eval_run / "checkpoints/last.pt"
    assert offline.main([f"checkpoint={checkpoint}", f"demos={memorybench_demos}", "episodes=1", f"out={out}"]) == 0
    report = json.loads((out / "offline.json").read_text())
    assert report["checkpoint"]["stage"] == "stage1" and report["checkpoint"]["step"] == 2
    assert list(report["tasks"]) == TASKS and report["episodes_per_task"] == 1  # the checkpoint's tasks
    for task, r in report["tasks"].items():
        assert r["episodes"] == 1
        assert set(r["overall"]) == {"count", "coarse_cm", "fine_cm", "rotation_deg", "gripper_acc", "collision_acc"}
        for branch in ("coarse_cm", "fine_cm"):
            assert set(r["overall"][branch]) == {"mean", "median", "within_1cm", "within_2cm", "within_5cm"}
            assert r["overall"][branch]["median"] >= 0
        assert len(r["per_keyframe"]) == r["overall"]["count"]  # one episode: one step per chain position
        assert {"accuracy", "count", "chance", "reason"} <= set(r["memory_decision"])
    markdown = (out / "offline.md").read_text()
    assert markdown.startswith("# Open-loop (teacher-forced) metrics") and "## PutBlockBack-v1 per keyframe" in markdown
    capsys.readouterr()

    empty = tmp_path / "empty"
    empty.mkdir()
    for argv, named in (
            ([f"checkpoint={tmp_path / 'nope.pt'}", f"demos={memorybench_demos}"], "nope.pt"),
            ([f"checkpoint={checkpoint}", f"demos={empty}"], "holds no <task>/episodes/"),
            ([f"checkpoint={checkpoint}", f"demos={memorybench_demos}", "tasks=Fog-v1"],
             "it holds episodes of PutBlockBack-v1, ReopenDrawer-v1"),
            ([f"checkpoint={checkpoint}", f"demos={memorybench_demos}", "clear_memory_at_decision=true"],
             "is a stage1 checkpoint without a memory")):
        with pytest.raises(SystemExit) as exc:
            offline.main([*argv, f"out={out}"])
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert named in err and err.strip().splitlines()[-1].startswith("python -m eval.offline: error:")


def test_eval_settings_never_block_a_resume():
    from sam2act_ms.utils.config import to_dict
    from trainer.config import compare_configs

    cfg = stage1_config(Path("demos"), Path("runs/x"), 2, eval_every=5)
    saved = to_dict(cfg)
    del saved["run"]["eval_every"], saved["data"]["eval_demos"], saved["data"]["eval_episodes"]  # an older run
    assert compare_configs(saved, cfg) == []
    assert compare_configs({**saved, "batch_size": 3}, cfg) == ["batch_size: 3 -> 2"]
