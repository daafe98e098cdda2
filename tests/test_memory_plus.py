"""SAM2Act+ on the CPU-scale SAM2Act policy: empty-bank equivalence, FIFO, stage-2 freezing, inference memory."""
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict

from synthetic_scenes import tabletop_observation
from sam2act_ms.models import load_model_config
from sam2act_ms.models.sam2act_plus import SAM2ActPlus, build_sam2act_plus, load_plus_config

CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "model"
CPU_YAML = CONFIGS / "sam2act_plus_cpu.yaml"


def build(overrides: list[str] | None = None, seed: int = 0) -> SAM2ActPlus:
    torch.manual_seed(seed)
    return build_sam2act_plus(load_plus_config(CPU_YAML, overrides))


def random_batch(b: int = 2, n: int = 1500, seed: int = 0, window: int | None = None) -> TensorDict:
    """A training batch (B,) (or a window batch (B, T)) of random scenes inside the bounds."""
    g = torch.Generator().manual_seed(seed)
    lead = (b,) if window is None else (b, window)
    lo, hi = torch.tensor([-0.3, -0.35, 0.0]), torch.tensor([0.4, 0.35, 0.5])
    return TensorDict({
        "points": lo + (hi - lo) * torch.rand(*lead, n, 3, generator=g),
        "rgb": torch.rand(*lead, n, 3, generator=g),
        "valid": torch.ones(*lead, n, dtype=torch.bool),
        "proprio": torch.rand(*lead, 4, generator=g),
        "lang_tokens": torch.randn(*lead, 6, 384, generator=g),
        "lang_mask": torch.ones(*lead, 6, dtype=torch.bool),
        "target_pos": lo + (hi - lo) * torch.rand(*lead, 3, generator=g),
        "target_quat": torch.tensor([1.0, 0.0, 0.0, 0.0]).expand(*lead, 4).clone(),
        "gripper_open": torch.ones(*lead, dtype=torch.long),
        "ignore_collision": torch.zeros(*lead, dtype=torch.long),
    }, batch_size=list(lead))


@pytest.fixture(scope="module")
def plus() -> SAM2ActPlus:
    return build().eval()


def test_empty_bank_gives_the_sam2act_output(plus):
    batch = random_batch()
    plus.reset()
    with torch.no_grad():
        memoryless = plus.policy.forward_coarse(batch)
        first = plus.forward_coarse(batch)
        second = plus.forward_coarse(batch)
    assert torch.equal(first.heatmap_logits, memoryless.heatmap_logits)
    assert torch.equal(first.feats.tokens, memoryless.feats.tokens)
    assert not torch.allclose(second.heatmap_logits, memoryless.heatmap_logits)
    assert torch.equal(second.feats.tokens, memoryless.feats.tokens)  # feats stay memoryless


def test_bank_is_fifo_oldest_to_newest():
    plus = build(["memory.num_maskmem=2"]).eval()
    expected = []
    with torch.no_grad():
        for step in range(4):
            out = plus.forward_coarse(random_batch(seed=step))
            expected.append(plus.memory.encode(out.feats.tokens, out.heatmap_logits))
    for view in range(3):
        stored = plus.bank.memories(view)
        assert len(stored) == 2
        for memory, want in zip(stored, expected[-2:]):
            assert torch.equal(memory, want[:, view])
    plus.reset()
    assert plus.bank.is_empty()


def test_stage2_step_trains_exactly_the_memory_and_the_coarse_upsampler():
    plus = build().train()
    plus.freeze_for_stage2()
    trainable = {name for name, p in plus.named_parameters() if p.requires_grad}
    expected = {f"memory.{n}" for n, _ in plus.memory.named_parameters()} | {
        f"policy.coarse.upsampler.{n}" for n, _ in plus.policy.coarse.upsampler.named_parameters()}
    assert trainable == expected
    assert any("level0_proj" in name for name in trainable)  # the SAM2-level projections feeding it
    before = {name: p.detach().clone() for name, p in plus.named_parameters()}

    # Every parameter goes to the optimizer, as a careless trainer would: frozen ones must still not move.
    optimizer = torch.optim.AdamW(plus.parameters(), lr=1e-3, weight_decay=0.1)
    loss, metrics = plus.forward_window(random_batch(window=3))
    assert torch.isfinite(loss) and set(metrics) == {"loss", "coarse_heatmap_first", "coarse_heatmap_last"}
    loss.backward()
    optimizer.step()

    assert plus.bank.is_empty()
    for name, p in plus.named_parameters():
        if name in trainable:
            assert p.grad is not None and torch.isfinite(p.grad).all(), name
        else:
            assert p.grad is None and torch.equal(p, before[name]), name
    assert any(not torch.equal(p, before[n]) for n, p in plus.named_parameters() if n in trainable)


def test_window_gradients_flow_through_the_memories():
    plus = build().train()
    plus.freeze_for_stage2()
    window = random_batch(window=2)
    plus.forward_window(window)[0].backward()
    # The memory encoder only reaches the loss through step 0's memory read at step 1.
    grad = plus.memory.encoder.out_proj.weight.grad
    assert grad is not None and grad.abs().sum() > 0


def test_a_window_from_precomputed_features_equals_the_full_window():
    """Stage 2 may compute the frozen memoryless features beforehand: loss and gradients stay the same."""
    plus = build().train()
    plus.freeze_for_stage2()
    window = random_batch(window=3)
    torch.manual_seed(1)  # the memory attention's dropout draws; the frozen features must draw nothing
    loss, _ = plus.forward_window(window)
    loss.backward()
    grads = {n: p.grad.clone() for n, p in plus.named_parameters() if p.grad is not None}
    plus.zero_grad(set_to_none=True)
    torch.manual_seed(1)
    with torch.no_grad():
        features = [plus.policy.coarse_features(window[:, t])[0] for t in range(3)]
    targets = window.select("target_pos")
    again, _ = plus.forward_window(targets, features)
    again.backward()
    assert torch.equal(again, loss)
    assert grads and all(torch.equal(p.grad, grads[n]) for n, p in plus.named_parameters() if p.grad is not None)
    with pytest.raises(ValueError, match="features has 2 steps, the window 3"):
        plus.forward_window(targets, features[:2])


def test_window_batch_must_be_a_b_by_t_tensordict(plus):
    with pytest.raises(ValueError, match=r"TensorDict of batch size \(B, T\), got dict"):
        plus.forward_window(random_batch(window=3).to_dict())
    with pytest.raises(ValueError, match=r"got TensorDict of batch size \(2,\)"):
        plus.forward_window(random_batch())


def test_predict_keeps_the_bank_across_keyframes_and_resets(plus):
    obs = tabletop_observation(batch=1, size=64, cameras=plus.policy.cfg.render.cameras)
    obs["agent"] = {"qpos": torch.tensor([[0.0, 0.0, 0.0, -2.0, 0.0, 2.0, 0.8, 0.04, 0.04]])}
    plus.policy.reset()
    memoryless = plus.policy.predict_keyframe(obs, "open the drawer").action()
    plus.reset()
    first = plus.predict_keyframe(obs, "open the drawer").action()
    for a, b in zip(first, memoryless):
        assert torch.equal(a, b)
    for step in range(2, 12):
        plus.predict_keyframe(obs, "open the drawer")
        assert plus.bank.num_entries(0) == min(step, plus.memory.cfg.num_maskmem)
    assert plus.policy.keyframe_index == 11
    plus.reset()
    assert plus.bank.is_empty() and plus.policy.keyframe_index == 0


def test_configs_extend_the_sam2act_configs():
    for plus_yaml, base_yaml in (("sam2act_plus.yaml", "sam2act.yaml"), ("sam2act_plus_cpu.yaml", "sam2act_cpu.yaml")):
        cfg = load_plus_config(CONFIGS / plus_yaml)
        base = load_model_config(str(CONFIGS / base_yaml))
        for section in ("render", "encoder", "mvt", "upsampler", "heads", "language", "proprio", "loss"):
            assert getattr(cfg, section) == getattr(base, section), section
    paper = load_plus_config(CONFIGS / "sam2act_plus.yaml").memory
    assert (paper.num_layers, paper.mem_dim, paper.num_maskmem) == (4, 64, 9)
    assert [paper.window_for(t) for t in ("ReopenDrawer-v1", "PutBlockBack-v1", "RearrangeBlock-v1")] == [8, 10, 10]
    assert load_plus_config(CPU_YAML, ["memory.window_per_task.ReopenDrawer-v1=5"]).memory.window_for(
        "ReopenDrawer-v1") == 5
    with pytest.raises(ValueError, match="bogus"):
        load_plus_config(CPU_YAML, ["memory.bogus=1"])
    with pytest.raises(ValueError, match="num_heads"):
        load_plus_config(CPU_YAML, ["memory.num_heads=3"])
