"""Memory encoder, memory attention and per-view FIFO bank on plain (B, V, C, h, w) token maps."""
import pytest
import torch

from sam2act_ms.models.memory import CoarseMemory, MemoryBank, MemoryConfig, heatmap_mask

C, MEM, GRID, HEATMAP = 32, 16, (4, 6), (16, 24)


def small_memory(num_maskmem: int = 3, grid: tuple[int, int] = GRID) -> CoarseMemory:
    cfg = MemoryConfig(num_layers=2, mem_dim=MEM, num_maskmem=num_maskmem, dim_feedforward=64, dropout=0.0,
                       mask_stride=4)
    return CoarseMemory(cfg, token_dim=C, token_grid=grid).eval()


def tokens(b: int = 2, v: int = 3, seed: int = 0) -> torch.Tensor:
    return torch.randn(b, v, C, *GRID, generator=torch.Generator().manual_seed(seed))


def fill(memory: CoarseMemory, bank: MemoryBank, steps: int, b: int = 2, seed: int = 0) -> None:
    for t in range(steps):
        x = tokens(b, bank.num_views, seed + t)
        bank.push(memory.encode(x, torch.randn(b, bank.num_views, *HEATMAP)))


def two_step_bank() -> tuple[CoarseMemory, MemoryBank, torch.Tensor]:
    """A small memory, its 3-view bank holding two steps' memories and a query (2, 3, C, *GRID) of other tokens."""
    memory = small_memory()
    bank = memory.new_bank(3)
    fill(memory, bank, 2)
    return memory, bank, tokens(seed=10)


def test_empty_bank_is_identity():
    memory = small_memory()
    bank = memory.new_bank(3)
    x = tokens()
    assert memory.condition(x, bank) is x


def test_memories_change_the_tokens():
    memory, bank, x = two_step_bank()
    with torch.no_grad():
        y = memory.condition(x, bank)
    assert y.shape == x.shape
    assert not torch.allclose(y, x)


def test_fifo_keeps_newest_entries_oldest_first():
    bank = MemoryBank(num_views=2, capacity=3)
    for step in range(5):
        bank.push(torch.full((1, 2, MEM, *GRID), float(step)))
    for view in range(2):
        assert bank.num_entries(view) == 3
        assert [m[0, 0, 0, 0].item() for m in bank.memories(view)] == [2.0, 3.0, 4.0]


def test_temporal_embedding_is_the_only_order_signal():
    memory, bank, x = two_step_bank()
    swapped = memory.new_bank(3)  # the same two memories, in the opposite order
    stacked = [torch.stack([bank.memories(v)[i] for v in range(3)], 1) for i in range(2)]
    swapped.push(stacked[1])
    swapped.push(stacked[0])
    with torch.no_grad():
        assert not torch.allclose(memory.condition(x, bank), memory.condition(x, swapped), atol=1e-5)
        memory.temporal_pos.zero_()
        torch.testing.assert_close(memory.condition(x, bank), memory.condition(x, swapped))


def test_banks_are_separate_per_view():
    memory, bank, x = two_step_bank()
    with torch.no_grad():
        full = memory.condition(x, bank)
        bank.clear(view=1)
        assert bank.num_entries(1) == 0 and bank.num_entries(0) == bank.num_entries(2) == 2
        partial = memory.condition(x, bank)
    torch.testing.assert_close(partial[:, 0], full[:, 0])
    torch.testing.assert_close(partial[:, 2], full[:, 2])
    assert torch.equal(partial[:, 1], x[:, 1])


def test_a_view_attends_only_to_its_own_memories():
    memory = small_memory()
    bank, other = memory.new_bank(3), memory.new_bank(3)
    for t in range(2):
        mem = memory.encode(tokens(seed=t), torch.randn(2, 3, *HEATMAP)).detach()
        changed = mem.clone()
        changed[:, 0] = torch.randn_like(changed[:, 0])
        bank.push(mem)
        other.push(changed)
    x = tokens(seed=10)
    with torch.no_grad():
        y, y_other = memory.condition(x, bank), memory.condition(x, other)
    assert not torch.allclose(y[:, 0], y_other[:, 0])
    torch.testing.assert_close(y[:, 1:], y_other[:, 1:])


def test_views_with_different_memory_counts():
    memory = small_memory()
    bank = memory.new_bank(3)
    fill(memory, bank, 1)
    bank.clear(view=2)
    fill(memory, bank, 1, seed=5)  # view 2 now holds 1 memory, views 0/1 hold 2
    x = tokens(seed=10)
    with torch.no_grad():
        y = memory.condition(x, bank)
        single = memory.new_bank(3)
        single.push(torch.stack([bank.memories(v)[-1] for v in range(3)], 1))
        torch.testing.assert_close(y[:, 2], memory.condition(x, single)[:, 2])


def test_gradients_flow_through_stored_memories():
    memory = small_memory().train()
    bank = memory.new_bank(2)
    first = tokens(v=2, seed=0).requires_grad_()
    bank.push(memory.encode(first, torch.randn(2, 2, *HEATMAP)))
    memory.condition(tokens(v=2, seed=1), bank).square().sum().backward()
    assert first.grad is not None and first.grad.abs().sum() > 0
    for name, p in memory.named_parameters():
        assert p.grad is not None, name


def test_rope_grid_matches_non_square_token_grid():
    memory = small_memory()
    bank = memory.new_bank(1)
    x = tokens(v=1)
    bank.push(memory.encode(x, torch.randn(2, 1, *HEATMAP)))
    with torch.no_grad():
        memory.condition(x, bank)
    for layer in memory.attention.layers:
        for attn in (layer.self_attn, layer.cross_attn_image):
            assert attn.freqs_cis.shape[0] == GRID[0] * GRID[1]


def test_batch_items_are_independent():
    memory, bank, x = two_step_bank()
    with torch.no_grad():
        y = memory.condition(x, bank)
        solo = memory.new_bank(3)
        for m in zip(*(bank.memories(v) for v in range(3))):
            solo.push(torch.stack(m, 1)[:1])
        torch.testing.assert_close(memory.condition(x[:1], solo), y[:1])


def test_heatmap_mask_is_shift_invariant_and_bounded():
    logits = torch.randn(3, 1, 16, 24)
    mask = heatmap_mask(logits, (16, 24))
    # float32 softmax rounds differently after a shift; the mask is in [-10, 10], so 1e-4 is exact enough
    torch.testing.assert_close(heatmap_mask(logits + 7.0, (16, 24)), mask, atol=1e-4, rtol=0)
    assert mask.min() >= -10 and mask.max() == pytest.approx(10.0)
    assert heatmap_mask(logits, (32, 48)).shape == (3, 1, 32, 48)


def test_bad_inputs_raise_clear_errors():
    memory = small_memory()
    bank = memory.new_bank(3)
    with pytest.raises(ValueError, match="tokens must be"):
        memory.condition(torch.randn(2, 3, C, 5, 5), bank)
    with pytest.raises(ValueError, match="bank has 3 views"):
        memory.condition(tokens(v=2), bank)
    with pytest.raises(ValueError, match="heatmap_logits"):
        memory.encode(tokens(), torch.randn(2, 2, *HEATMAP))
    bank.push(torch.zeros(2, 3, MEM, *GRID))
    with pytest.raises(ValueError, match="clear the bank"):
        bank.push(torch.zeros(4, 3, MEM, *GRID))
    with pytest.raises(IndexError, match="view 3"):
        bank.clear(view=3)
    with pytest.raises(ValueError, match="mask_stride"):
        MemoryConfig(mask_stride=12)


def test_paper_scale_shapes():
    memory = CoarseMemory(MemoryConfig(), token_dim=128, token_grid=(16, 16)).eval()
    assert len(memory.attention.layers) == 4 and memory.temporal_pos.shape == (9, 64)
    x = torch.randn(1, 3, 128, 16, 16)
    mem = memory.encode(x, torch.randn(1, 3, 224, 224))
    assert mem.shape == (1, 3, 64, 16, 16)
