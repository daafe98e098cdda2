"""Published weights (``eval.publish``, ``sam2act_ms.models.published``): a policy's weights as safetensors and a JSON
beside them act exactly like the checkpoint they came from, a changed file is refused, and every file the repository
publishes (``results/weights/``, named by the rows of ``results/memorybench_cpu.json``) is intact and builds its
network."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from eval import publish
from eval.memorybench_report import NAMES
from eval.memorybench_rows import BASELINE, read_table
from sam2act_ms.models import load_model_config
from sam2act_ms.models.checkpoint import load_policy
from sam2act_ms.models.policy import SAM2ActPolicy, build_policy
from sam2act_ms.models.published import check_published, record_path
from sam2act_ms.utils.io import sha256_file
from sam2act_ms.models.sam2act_plus import SAM2ActPlus, build_sam2act_plus, load_plus_config
from sam2act_ms.utils.cli import InputError, MissingInputError
from sam2act_ms.utils.config import to_dict
from synthetic_scenes import tabletop_observation

REPO = Path(__file__).resolve().parents[1]
CLASSES = {"SAM2Act": SAM2ActPolicy, "SAM2Act+": SAM2ActPlus}
INSTRUCTION = "open the drawer"
CODE = {"commit": "0123456789abcdef0123456789abcdef01234567", "dirty": False}


def build(network: str) -> tuple[SAM2ActPolicy | SAM2ActPlus, dict]:
    """A fresh CPU-scale network (random weights) and its config as a checkpoint stores it."""
    torch.manual_seed(0)
    if network == "SAM2Act":
        cfg = load_model_config(REPO / "configs/model/sam2act_cpu.yaml")
        return build_policy(cfg), to_dict(cfg)
    cfg = load_plus_config(REPO / "configs/model/sam2act_plus_cpu.yaml")
    return build_sam2act_plus(cfg), to_dict(cfg)


def write_checkpoint(path: Path, network: str) -> SAM2ActPolicy | SAM2ActPlus:
    """A trainer-style checkpoint of a fresh network at ``path`` (no training) -> the network, in eval mode."""
    model, model_config = build(network)
    torch.save({"format_version": 1, "stage": "stage1" if network == "SAM2Act" else "stage2", "step": 7, "model_config": model_config,
                "model": model.state_dict(), "optimizer": {"state": {}, "param_groups": []},
                "config": {"run": {"steps": 7}}, "saved_at": 1234.5, "train_seconds": 60.0, "code": CODE,
                "data": {"tasks": ["ReopenDrawer-v1"], "image_size": 32,
                         "demonstrator_versions": {"ReopenDrawer-v1": ["a1b2c3d4e5f60718"]}}}, path)
    return model.eval()


def actions(policy: SAM2ActPolicy | SAM2ActPlus, steps: int = 2) -> list[tuple[torch.Tensor, ...]]:
    """``predict`` over ``steps`` keyframe steps of one episode (SAM2Act+ keeps its memory between them)."""
    core = policy.policy if isinstance(policy, SAM2ActPlus) else policy
    cfg = core.cfg.language
    g = torch.Generator().manual_seed(1)
    core.instructions.register(INSTRUCTION, torch.randn(cfg.max_tokens, cfg.text_dim, generator=g),
                               torch.arange(cfg.max_tokens) < 4)
    obs = tabletop_observation(batch=1, size=32, cameras=core.cfg.render.cameras)
    obs["agent"] = {"qpos": torch.tensor([[0.0, 0.0, 0.0, -2.0, 0.0, 2.0, 0.8, 0.04, 0.04]])}
    policy.reset()
    torch.manual_seed(0)
    return [policy.predict_keyframe(obs, INSTRUCTION).action() for _ in range(steps)]


@pytest.mark.parametrize("network", ["SAM2Act", "SAM2Act+"])
def test_published_weights_act_exactly_like_their_checkpoint(tmp_path, network, capsys):
    checkpoint = tmp_path / "last.pt"
    original = write_checkpoint(checkpoint, network)
    out = tmp_path / "weights/ReopenDrawer-v1/policy.safetensors"
    assert publish.main([f"checkpoint={checkpoint}", f"out={out}"]) == 0
    assert f"{network} at step 7" in capsys.readouterr().out

    record = json.loads(record_path(out).read_text())
    assert record["network"] == network and record["step"] == 7 and record["sha256"] == sha256_file(out)
    assert record["model_config"] == json.loads(json.dumps(build(network)[1]))  # the whole config, as JSON
    assert record["training_config"] == {"run": {"steps": 7}} and record["saved_at"] == 1234.5
    assert record["code"]["training"] == CODE and set(record["code"]["publishing"]) == {"commit", "dirty"}
    assert record["demonstrator_versions"] == {"ReopenDrawer-v1": ["a1b2c3d4e5f60718"]}
    assert "minutes" not in record and "curves" not in record, "none given, no metrics beside the checkpoint"
    assert not list(out.parent.glob(".*.tmp"))  # written atomically: no temporary file left

    loaded, info = load_policy(out)
    assert type(loaded) is CLASSES[network] and not loaded.training
    assert info == {"stage": record["stage"], "step": 7, "saved_at": 1234.5, "data": record["data"]}
    theirs, ours = original.state_dict(), loaded.state_dict()
    assert list(theirs) == list(ours) and all(torch.equal(theirs[k], ours[k]) for k in theirs)
    for a, b in zip(actions(original), actions(loaded), strict=True):
        assert all(torch.equal(x, y) for x, y in zip(a, b, strict=True))


def test_the_minutes_and_the_learning_curve_that_made_the_weights_are_recorded(tmp_path, capsys):
    run = tmp_path / "stage1"
    checkpoint, out = run / "checkpoints" / "last.pt", tmp_path / "w.safetensors"
    checkpoint.parent.mkdir(parents=True)
    write_checkpoint(checkpoint, "SAM2Act")
    (run / "metrics.jsonl").write_text("\n".join(json.dumps(r) for r in (
        {"step": 5, "train/loss": 3.0}, {"step": 10, "eval/ReopenDrawer-v1/fine_cm_median": 4.5, "eval/Other-v1/x": 1},
        {"step": 20, "eval/ReopenDrawer-v1/fine_cm_median": 2.25})) + "\n")
    assert publish.main([f"checkpoint={checkpoint}", f"out={out}", "minutes.demos=9.5", "minutes.train=52"]) == 0
    record = json.loads(record_path(out).read_text())
    assert record["minutes"] == {"demos": 9.5, "train": 52.0}
    assert record["curves"] == {"ReopenDrawer-v1": [[10, {"fine_cm_median": 4.5}], [20, {"fine_cm_median": 2.25}]]}, \
        "the checkpoint's tasks only, from its run's metrics"
    capsys.readouterr()
    with pytest.raises(SystemExit):
        publish.main([f"checkpoint={checkpoint}", f"out={out}", "minutes.train=52"])
    assert "minutes lacks demos; give each of minutes.demos and minutes.train, or none" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        publish.main([f"checkpoint={checkpoint}", f"out={out}", "minutes.demos=-1", "minutes.train=52"])
    assert "minutes.demos must be >= 0, got -1" in capsys.readouterr().err


def test_the_same_weights_published_again_are_the_same_file(tmp_path, capsys):
    """Evaluation records name weights by their file's sha256: publishing a checkpoint again (a retraining that
    comes out the same) must give the same bytes. safetensors orders several metadata keys at random per call."""
    checkpoint = tmp_path / "last.pt"
    write_checkpoint(checkpoint, "SAM2Act")
    files = []
    for i in range(6):
        out = tmp_path / f"w{i}.safetensors"
        assert publish.main([f"checkpoint={checkpoint}", f"out={out}"]) == 0
        files.append(out.read_bytes())
    capsys.readouterr()
    assert all(blob == files[0] for blob in files[1:])


def test_weights_that_differ_from_their_record_are_refused(tmp_path, capsys):
    checkpoint = tmp_path / "last.pt"
    write_checkpoint(checkpoint, "SAM2Act")
    out = tmp_path / "sam2act.safetensors"
    publish.main([f"checkpoint={checkpoint}", f"out={out}"])
    blob = bytearray(out.read_bytes())
    blob[-1] ^= 0x01  # one bit of the last weight
    out.write_bytes(bytes(blob))
    with pytest.raises(InputError, match=r"sha256 [0-9a-f]{64} differs from [0-9a-f]{64} recorded in "
                                         r"sam2act.json; the file is not the one published"):
        load_policy(out)

    from eval.__main__ import main as eval_main

    with pytest.raises(SystemExit) as exit_info:
        eval_main([f"checkpoint={out}", "tasks=ReopenDrawer-v1", f"out={tmp_path / 'eval'}"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exit_info.value.code == 2 and len(err) == 1
    assert err[0].startswith("python -m eval: error: ") and "sam2act.safetensors: sha256" in err[0]

    publish.main([f"checkpoint={checkpoint}", f"out={out}"])  # intact again
    record = json.loads(record_path(out).read_text())
    record_path(out).write_text(json.dumps({**record, "format_version": 0}))  # a record of another layout
    with pytest.raises(InputError, match=r"sam2act.json is of format_version 0; this code reads 1: publish the "
                                         r"trainer checkpoint again with `python -m eval.publish`"):
        load_policy(out)

    record_path(out).unlink()
    with pytest.raises(MissingInputError, match="its record sam2act.json is missing"):
        load_policy(out)
    with pytest.raises(SystemExit):
        publish.main([f"checkpoint={out}", f"out={tmp_path / 'again.safetensors'}"])
    assert "its record sam2act.json is missing" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        publish.main([f"checkpoint={checkpoint}", f"out={tmp_path / 'weights.pt'}"])
    assert "published weights are written as *.safetensors" in capsys.readouterr().err


def test_every_published_weights_file_is_intact_and_builds_its_network():
    """Every ``results/weights/**/*.safetensors`` matches the sha256 its JSON records and builds the network the
    JSON names. Every row of ``results/memorybench_cpu.json`` that names weights names one of those files with its
    sha256 and its policy; a row says explicitly that it has none with ``"weights": null`` (the random baseline's,
    or a row built without ``--publish-weights``). Only rows from before provenance was recorded (no ``provenance``
    key) may lack the ``weights`` key, and they must lack every provenance field."""
    published = sorted((REPO / "results/weights").glob("**/*.safetensors"))
    for path in published:
        record = check_published(path)
        policy, info = load_policy(path)
        assert type(policy) is CLASSES[record["network"]], path
        assert info["step"] == record["step"]

    table = read_table(REPO / "results/memorybench_cpu.json")
    assert table, "results/memorybench_cpu.json holds no rows"
    for task, rows in table.items():
        for policy, row in rows.items():
            where = f"results/memorybench_cpu.json {task} {policy}"
            if "provenance" not in row:  # a row from before provenance was recorded
                assert "weights" not in row, where
                continue
            assert "weights" in row, f"{where}: a row with provenance must say whether it has weights"
            if row["weights"] is None:
                continue
            assert policy != BASELINE, f"{where}: the random baseline has no weights"
            path = REPO / row["weights"]["path"]
            assert path in published, f"{where}: {row['weights']['path']} is not a published weights file"
            assert sha256_file(path) == row["weights"]["sha256"], where
            record = check_published(path)
            assert record["network"] == NAMES[policy] and task in record["data"]["tasks"], where


def test_a_trained_checkpoint_published_evaluates_as_the_checkpoint_does(memorybench_demos, tmp_path, capsys):
    """A real (one-step) stage-1 run: its summary and checkpoint record where they came from, and ``python -m eval``
    and ``python -m eval.offline`` give the same numbers on its published weights as on its checkpoint."""
    import eval.__main__ as eval_cli
    from eval import offline
    from sam2act_ms.data.episode_file import episode_paths
    from trainer import stage1_loop as stage1
    from trainer.config import DataConfig, OptimConfig, RunConfig

    run_dir = tmp_path / "stage1"
    summary = stage1.train(stage1.Stage1Config(
        model=str(REPO / "configs/model/sam2act_cpu.yaml"), batch_size=2,
        data=DataConfig(demos=str(memorybench_demos), tasks=["ReopenDrawer-v1"], replay=str(tmp_path / "replay"),
                        starts_every=20),
        optim=OptimConfig(warmup_steps=1), run=RunConfig(dir=str(run_dir), steps=1, image_every=0, device="cpu")))
    version = json.loads(episode_paths(memorybench_demos / "ReopenDrawer-v1", 0)["json"].read_text())[
        "sam2act_ms"]["demonstrator_version"]
    assert summary["demonstrator_versions"] == {"ReopenDrawer-v1": [version]}
    assert set(summary["code"]) == {"commit", "dirty"} and summary["machine"]["cpus"] >= 1

    checkpoint, weights = run_dir / "checkpoints/last.pt", tmp_path / "weights/sam2act.safetensors"
    assert publish.main([f"checkpoint={checkpoint}", f"out={weights}"]) == 0
    record = json.loads(record_path(weights).read_text())
    assert record["demonstrator_versions"] == {"ReopenDrawer-v1": [version]}
    assert record["code"]["training"] == summary["code"] and record["training_config"]["run"]["steps"] == 1

    reports = {}
    for name, path in (("checkpoint", checkpoint), ("published", weights)):
        out = tmp_path / name
        assert eval_cli.main([f"checkpoint={path}", "episodes=1", "max_keyframes=1", f"out={out / 'eval'}"]) == 0
        assert offline.main([f"checkpoint={path}", f"demos={memorybench_demos}", "tasks=ReopenDrawer-v1",
                             "episodes=1", "device=cpu", f"out={out / 'offline'}"]) == 0
        closed = json.loads((out / "eval/none/results.json").read_text())
        episodes = [{k: v for k, v in e.items() if k != "seconds"} for e in closed["episodes"]["ReopenDrawer-v1"]]
        reports[name] = (closed["tasks"], episodes, json.loads((out / "offline/offline.json").read_text())["tasks"])
    capsys.readouterr()
    assert reports["published"] == reports["checkpoint"]
