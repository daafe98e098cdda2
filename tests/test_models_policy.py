"""The SAM2Act policy end to end: shapes on both configs, the memory hook, the ablations, overfitting, predict; the
evaluation protocol that SAM2Act, SAM2Act+ and the random baseline implement; no import circle in the models."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from eval.baselines import RandomPosePolicy
from model_batches import PAPER_CONFIG, cpu_config, synthetic_batch
from synthetic_scenes import tabletop_observation
from sam2act_ms.models import build_policy, gripper_open_from_fingers, load_model_config, make_proprio
from sam2act_ms.models.protocol import KeyframePolicy, KeyframePrediction
from sam2act_ms.models.sam2act_plus import build_sam2act_plus, load_plus_config
from sam2act_ms.models.upsampler import MultiResUpsampler, SingleConvexUpsampler

REPO = Path(__file__).resolve().parents[1]
MODELS = REPO / "sam2act_ms" / "models"

ACTION_KEYS = {"position": ((3,), torch.float32), "quaternion": ((4,), torch.float32),
               "gripper_open": ((), torch.bool), "ignore_collision": ((), torch.bool)}


def _check_outputs(out: dict, cfg, batch_size: int, with_action: bool) -> None:
    s, bins = cfg.render.img_size, cfg.heads.rotation_bins
    expected = {"coarse_logits": (batch_size, 3, s, s), "fine_logits": (batch_size, 3, s, s),
                "fine_center": (batch_size, 3), "fine_point": (batch_size, 3),
                "rotation_logits": (batch_size, 3, bins), "gripper_logits": (batch_size, 2),
                "collision_logits": (batch_size, 2)}
    for key, shape in expected.items():
        assert out[key].shape == shape and out[key].dtype == torch.float32, key
        assert torch.isfinite(out[key]).all(), key
    if with_action:
        for key, (shape, dtype) in ACTION_KEYS.items():
            assert out[key].shape == (batch_size, *shape) and out[key].dtype == dtype, key
        lo, hi = torch.tensor(cfg.render.scene_lo), torch.tensor(cfg.render.scene_hi)
        assert ((out["position"] >= lo - 1e-4) & (out["position"] <= hi + 1e-4)).all()
        assert torch.allclose(out["quaternion"].norm(dim=-1), torch.ones(batch_size), atol=1e-5)


def test_cpu_config_training_step_and_inference_shapes():
    torch.manual_seed(0)
    cfg = cpu_config()
    policy = build_policy(cfg)
    batch = synthetic_batch(cfg, 3)
    loss, metrics = policy.compute_loss(batch)
    assert loss.dim() == 0 and torch.isfinite(loss)
    assert set(metrics) >= {"coarse_heatmap", "fine_heatmap", "rot_x", "rot_y", "rot_z", "gripper", "collision"}
    loss.backward()
    no_grad = [n for n, p in policy.named_parameters()
               if p.requires_grad and (p.grad is None or p.grad.abs().sum() == 0)]
    assert no_grad == []  # every trainable weight, SAM2 level projections included, is on the loss path

    policy.eval()
    with torch.no_grad():
        out = policy(batch)
    _check_outputs(out, cfg, 3, with_action=True)
    # inference centres the fine views on the coarse prediction
    assert torch.equal(out["fine_center"], policy.forward_coarse(batch).point_cube)


def test_paper_config_forward_batch_one():
    torch.manual_seed(0)
    cfg = load_model_config(PAPER_CONFIG)
    policy = build_policy(cfg).eval()
    assert policy.encoder.size == "base_plus" and cfg.mvt.token_dim == 128 and cfg.token_grid == 16
    batch = synthetic_batch(cfg, 1)
    with torch.no_grad():
        out = policy(batch)
    _check_outputs(out, cfg, 1, with_action=True)


@pytest.mark.parametrize("overrides,upsampler_type,has_encoder,uses_levels", [
    ((), MultiResUpsampler, True, True),
    (("upsampler.mode=single",), SingleConvexUpsampler, True, False),  # original RVT-2 convex upsampling
    (("upsampler.use_encoder_levels=false",), MultiResUpsampler, True, False),  # no multi-resolution inputs
    (("encoder.enabled=false", "upsampler.mode=single"), SingleConvexUpsampler, False, False),  # RVT-2 baseline
])
def test_ablation_switches_build_train_and_run(overrides, upsampler_type, has_encoder, uses_levels):
    torch.manual_seed(0)
    cfg = cpu_config(*overrides)
    policy = build_policy(cfg)
    assert isinstance(policy.coarse.upsampler, upsampler_type)
    assert (policy.encoder is not None) == has_encoder
    batch = synthetic_batch(cfg, 2)
    loss, _ = policy.compute_loss(batch)
    loss.backward()
    assert torch.isfinite(loss)

    policy.eval()
    with torch.no_grad():
        coarse = policy.forward_coarse(batch)
        _check_outputs(policy(batch), cfg, 2, with_action=True)
        assert (len(coarse.feats.skips) == 2) == uses_levels
        if uses_levels:  # the SAM2 levels reach the heatmap
            bumped = type(coarse.feats)(coarse.feats.tokens, tuple(s + 1.0 for s in coarse.feats.skips))
            assert not torch.allclose(policy.coarse.decode(bumped), coarse.heatmap_logits)


@pytest.fixture
def one_thread():
    """The overfit loops are many small steps: on a shared 2-core machine a second intra-op thread mostly spins
    (5x slower under load), so they run on one and restore the setting."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def _overfit(cfg, batch, steps: int, lr: float) -> tuple[list[float], torch.Tensor]:
    """Adam with a linear decay on one batch -> the training losses and the final inference position errors (m)."""
    policy = build_policy(cfg)
    params = [p for p in policy.parameters() if p.requires_grad]
    opt = torch.optim.Adam(params, lr=lr)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda i: 1.0 - i / steps)
    losses = []
    for _ in range(steps):
        loss, _ = policy.compute_loss(batch)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        losses.append(loss.item())
    policy.eval()
    with torch.no_grad():
        out = policy(batch)
    assert torch.equal(out["gripper_open"], batch["gripper_open"].bool())
    assert torch.equal(out["ignore_collision"], batch["ignore_collision"].bool())
    return losses, (out["position"] - batch["target_pos"]).norm(dim=-1)


def test_overfits_a_tiny_batch(one_thread):
    torch.manual_seed(0)
    cfg = cpu_config()
    losses, errors = _overfit(cfg, synthetic_batch(cfg, 2), steps=100, lr=2e-3)
    final = sum(losses[-5:]) / 5
    assert final < 0.1 * losses[0], (losses[0], final)
    assert errors.max() < 0.01, errors


@pytest.mark.slow
def test_overfits_a_batch_of_eight(one_thread):
    torch.manual_seed(0)
    cfg = cpu_config()
    losses, errors = _overfit(cfg, synthetic_batch(cfg, 8, seed=3), steps=300, lr=1e-3)
    assert sum(losses[-10:]) / 10 < 0.1 * losses[0]
    assert errors.max() < 0.01, errors


def test_predict_from_a_maniskill_observation_tracks_keyframes():
    torch.manual_seed(0)
    cfg = cpu_config()
    policy = build_policy(cfg)
    instruction = "push the button"
    policy.instructions.register(instruction, torch.randn(cfg.language.max_tokens, cfg.language.text_dim),
                                 torch.arange(cfg.language.max_tokens) < 4)
    obs = tabletop_observation(batch=2, size=32, cameras=cfg.render.cameras)
    obs["agent"] = {"qpos": torch.tensor([[0.0] * 7 + [0.04, 0.04], [0.0] * 7 + [0.01, 0.012]])}

    policy.reset()
    first = policy.batch_from_obs(obs, instruction, torch.device("cpu"))["proprio"]
    assert torch.allclose(first, torch.tensor([[1.0, 0.04, 0.04, 1.0], [0.0, 0.01, 0.012, 1.0]]))
    position, quat, gripper_open, ignore_collision = policy.predict_keyframe(obs, instruction).action()
    assert policy.training  # predict restores the mode
    for value, (key, (shape, dtype)) in zip((position, quat, gripper_open, ignore_collision), ACTION_KEYS.items()):
        assert value.shape == (2, *shape) and value.dtype == dtype, key
    assert policy.keyframe_index == 1
    second = policy.batch_from_obs(obs, instruction, torch.device("cpu"))["proprio"]
    assert torch.allclose(second[:, 3], torch.full((2,), 1.0 - 2.0 / 24))
    policy.reset()
    assert policy.keyframe_index == 0


def test_proprio_features():
    cfg = cpu_config().proprio
    fingers = torch.tensor([[0.04, 0.039], [0.04, 0.02], [0.0, 0.0], [0.045, 0.041]])
    assert gripper_open_from_fingers(fingers).tolist() == [True, False, False, True]
    proprio = make_proprio(fingers, 24, cfg)
    assert torch.allclose(proprio[:, 3], torch.full((4,), -1.0))  # last keyframe of a 25-keyframe episode
    assert proprio[:, 1:3].max() <= 0.04
    assert torch.allclose(make_proprio(fingers, 100, cfg)[:, 3], proprio[:, 3])  # clamped


def _observation(cameras: tuple[str, ...]) -> dict:
    obs = tabletop_observation(batch=1, size=32, cameras=cameras)
    obs["agent"] = {"qpos": torch.tensor([[0.0, 0.0, 0.0, -2.0, 0.0, 2.0, 0.8, 0.04, 0.04]])}
    return obs


def _prediction_vector(p: KeyframePrediction) -> torch.Tensor:
    return torch.cat([p.position.flatten(), p.quaternion.flatten(), p.gripper_open.float(),
                      p.ignore_collision.float()])


def test_sam2act_sam2act_plus_and_the_random_baseline_are_keyframe_policies():
    torch.manual_seed(0)
    sam2act = build_policy(cpu_config()).eval()
    plus = build_sam2act_plus(load_plus_config(REPO / "configs/model/sam2act_plus_cpu.yaml")).eval()
    random_pose = RandomPosePolicy()
    instruction = "open the drawer"
    for network in (sam2act, plus.policy):
        language = network.cfg.language
        network.instructions.register(instruction, torch.randn(language.max_tokens, language.text_dim),
                                      torch.arange(language.max_tokens) < 4)
    assert plus.cfg.render.cameras == sam2act.cfg.render.cameras
    obs = _observation(tuple(sam2act.cfg.render.cameras))
    for policy, memory, coarse in ((sam2act, False, True), (plus, True, True), (random_pose, False, False)):
        assert isinstance(policy, KeyframePolicy) and policy.has_memory is memory and policy.cfg is not None
        policy.reset(3)
        prediction = policy.predict_keyframe(obs, instruction)
        assert isinstance(prediction, KeyframePrediction)
        assert prediction.position.shape == (1, 3) and prediction.quaternion.shape == (1, 4)
        assert prediction.gripper_open.shape == prediction.ignore_collision.shape == (1,)
        assert prediction.gripper_open.dtype == prediction.ignore_collision.dtype == torch.bool
        assert prediction.coarse_position.shape == (1, 3)
        assert prediction.coarse_position.isfinite().all() == coarse  # NaN: no coarse branch
    assert plus.cfg is plus.policy.cfg and plus.cfg.memory.num_maskmem > 0  # built from its SAM2Act+ config

    # SAM2Act+: clear_memory empties the bank and keeps the keyframe step, reset(seed) empties both
    assert not plus.bank.is_empty()
    plus.clear_memory()
    assert plus.bank.is_empty() and plus.policy.keyframe_index == 1
    plus.predict_keyframe(obs, instruction)
    plus.reset(4)
    assert plus.bank.is_empty() and plus.policy.keyframe_index == 0

    # the random baseline: reset(seed) keys the episode's draws
    def first_two(seed: int) -> list[torch.Tensor]:
        random_pose.reset(seed)
        return [_prediction_vector(random_pose.predict_keyframe(obs, instruction)) for _ in range(2)]

    assert all(torch.equal(a, b) for a, b in zip(first_two(3), first_two(3)))
    assert not torch.equal(torch.stack(first_two(3)), torch.stack(first_two(4)))


def _imported_models(path: Path) -> set[str]:
    """The ``sam2act_ms.models`` modules that ``path`` imports anywhere (module level or inside a function)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level == 1:
                base = f"sam2act_ms.models.{base}" if base else "sam2act_ms.models"
            if base == "sam2act_ms.models":
                found |= {f"{base}.{alias.name}" for alias in node.names}
            elif base.startswith("sam2act_ms.models."):
                found.add(base)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("sam2act_ms.models.")}
    return {name for name in found if (MODELS / f"{name.rsplit('.', 1)[1]}.py").is_file()}


def test_the_model_modules_import_each_other_without_a_circle():
    graph = {f"sam2act_ms.models.{p.stem}": _imported_models(p) for p in MODELS.glob("*.py") if p.stem != "__init__"}
    done: set[str] = set()

    def visit(module: str, path: tuple[str, ...]) -> None:
        assert module not in path, f"import circle: {' -> '.join(path[path.index(module):] + (module,))}"
        if module not in done:
            for imported in graph[module]:
                visit(imported, path + (module,))
            done.add(module)

    for module in graph:
        visit(module, ())


@pytest.mark.parametrize("module", ["checkpoint", "policy", "sam2act_plus"])
def test_each_model_module_imports_first_in_a_fresh_interpreter(module):
    code = f"import sam2act_ms.models.{module}, sys; assert 'mani_skill' not in sys.modules"
    run = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
