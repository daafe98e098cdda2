"""Synthetic memory task: the answer was shown only at the first step of a window.

Each view sees a cue (one of K cells lit) at step 0, distractor cues at the middle steps and a blank image at
the last step; the target heatmap peak is always the step-0 cue. The last observations of all windows are
identical, so a memoryless model gives every window the same last-step heatmap and scores at most chance on a
balanced set, while the memory path (encoder -> per-view bank -> memory attention) has to carry the cue across the
window. The fast test uses a tiny conv token model around ``CoarseMemory``; the slow one runs SAM2Act+ stage-2
training on the CPU-scale policy with point clouds.
"""
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
import torch.nn.functional as F
from torch import nn

from sam2act_ms.models.memory import CoarseMemory, MemoryConfig

V, K, T = 2, 4, 4  # views, cue cells, window length
GRID, STRIDE, C = 4, 4, 32
SIZE = GRID * STRIDE  # 16x16 images and heatmaps
CELLS = torch.tensor([[2, 2], [2, 13], [13, 2], [13, 13]])  # (row, col) of the K cue cells


def make_windows(b: int, gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Observations (b, T, V, 1, S, S) and target cells (b, V)."""
    cues = torch.randint(K, (b, V), generator=gen)
    shown = torch.randint(K, (b, T, V), generator=gen)
    shown[:, 0] = cues
    obs = torch.zeros(b, T, V, 1, SIZE, SIZE)
    rows, cols = CELLS[shown][..., 0], CELLS[shown][..., 1]
    bi, ti, vi = torch.meshgrid(torch.arange(b), torch.arange(T), torch.arange(V), indexing="ij")
    obs[bi, ti, vi, 0, rows, cols] = 1.0
    obs[:, -1] = 0.0  # the last observation is blank for every window
    return obs, cues


class TinyCoarse(nn.Module):
    """Patchify -> token map (B, V, C, 4, 4) -> optional memory -> pixel-shuffle heatmap logits (B, V, 16, 16)."""

    def __init__(self, use_memory: bool) -> None:
        super().__init__()
        self.patchify = nn.Conv2d(1, C, STRIDE, stride=STRIDE)
        self.mix = nn.Sequential(nn.GELU(), nn.Conv2d(C, C, 1))
        self.head = nn.Sequential(nn.Conv2d(C, C, 1), nn.GELU(), nn.Conv2d(C, STRIDE * STRIDE, 1), nn.PixelShuffle(STRIDE))
        cfg = MemoryConfig(num_layers=2, mem_dim=16, num_maskmem=T - 1, dim_feedforward=64, dropout=0.0,
                           mask_stride=STRIDE)
        self.memory = CoarseMemory(cfg, token_dim=C, token_grid=(GRID, GRID)) if use_memory else None

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """obs (B, T, V, 1, S, S) -> heatmap logits (B, T, V, S, S), unrolled in order."""
        b = obs.shape[0]
        bank = self.memory.new_bank(V) if self.memory is not None else None
        logits = []
        for t in range(obs.shape[1]):
            tokens = self.mix(self.patchify(obs[:, t].flatten(0, 1))).unflatten(0, (b, V))
            x = self.memory.condition(tokens, bank) if bank is not None else tokens
            step_logits = self.head(x.flatten(0, 1)).view(b, V, SIZE, SIZE)
            if bank is not None:
                bank.push(self.memory.encode(tokens, step_logits))
            logits.append(step_logits)
        return torch.stack(logits, 1)


def cue_index(cells: torch.Tensor) -> torch.Tensor:
    """Flat pixel index (row * S + col) of cue cells."""
    return CELLS[cells][..., 0] * SIZE + CELLS[cells][..., 1]


def train_and_score(use_memory: bool, steps: int = 200) -> float:
    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(1)
    model = TinyCoarse(use_memory)
    opt = torch.optim.Adam(model.parameters(), lr=2e-3)
    for _ in range(steps):
        obs, cues = make_windows(32, gen)
        logits = model(obs).flatten(-2)  # (B, T, V, S*S)
        target = cue_index(cues)[:, None].expand(-1, T, -1)
        loss = F.cross_entropy(logits.flatten(0, 2), target.flatten())
        opt.zero_grad()
        loss.backward()
        opt.step()
    model.eval()
    # Balanced evaluation: every combination of cues on the two views, with random distractors.
    cues = torch.cartesian_prod(torch.arange(K), torch.arange(K)).repeat(16, 1)
    obs, _ = make_windows(cues.shape[0], torch.Generator().manual_seed(2))
    obs[:, 0] = 0.0
    rows, cols = CELLS[cues][..., 0], CELLS[cues][..., 1]
    bi, vi = torch.meshgrid(torch.arange(cues.shape[0]), torch.arange(V), indexing="ij")
    obs[bi, 0, vi, 0, rows, cols] = 1.0
    with torch.no_grad():
        last = model(obs)[:, -1].flatten(-2)  # (N, V, S*S)
    return (last.argmax(-1) == cue_index(cues)).float().mean().item()


def test_memoryless_model_is_at_chance():
    assert train_and_score(use_memory=False, steps=60) <= 1.0 / K + 1e-6


def test_memory_model_solves_the_task():
    assert train_and_score(use_memory=True) > 0.95


# ---------------------------------------------------------------------------------------------------------------------
# The same task for SAM2Act+ on the CPU-scale policy (stage-2 training: frozen, randomly initialised SAM2Act network,
# trainable memory + coarse upsampler): a red blob on a fixed table at one of two places at step 0, only the table
# afterwards; the target is the blob at every step.
BLOB_CENTRES = torch.tensor([[0.2, 0.25, 0.05], [0.2, -0.25, 0.05]])


def point_cloud_windows(cues: torch.Tensor, steps: int) -> TensorDict:
    """cues (B,) in {0, 1} -> a SAM2Act+ window batch (B, T); last steps identical for all B."""
    g = torch.Generator().manual_seed(0)
    b = cues.shape[0]
    xy = torch.rand(400, 2, generator=g) * torch.tensor([0.8, 1.0]) + torch.tensor([-0.3, -0.5])
    table = torch.cat([xy, torch.zeros(400, 1)], -1).expand(b, steps, -1, -1)
    blob = (BLOB_CENTRES[cues][:, None, None] + 0.03 * torch.randn(100, 3, generator=g)).expand(-1, steps, -1, -1)
    blob = torch.cat([blob[:, :1], torch.zeros_like(blob[:, 1:])], 1)  # nothing left of the blob after step 0
    valid = torch.ones(b, steps, 500, dtype=torch.bool)
    valid[:, 1:, 400:] = False
    rgb = torch.cat([torch.full((400, 3), 0.5), torch.tensor([0.9, 0.1, 0.1]).expand(100, 3)])
    return TensorDict({"points": torch.cat([table, blob], 2), "rgb": rgb.expand(b, steps, -1, -1), "valid": valid,
                       "proprio": torch.zeros(b, steps, 4), "lang_tokens": torch.zeros(b, steps, 4, 384),
                       "lang_mask": torch.ones(b, steps, 4, dtype=torch.bool),
                       "target_pos": BLOB_CENTRES[cues][:, None].expand(-1, steps, -1).clone()}, batch_size=[b, steps])


@pytest.mark.slow
def test_sam2act_plus_solves_the_task_on_point_clouds():
    from sam2act_ms.models.sam2act_plus import build_sam2act_plus, load_plus_config

    torch.manual_seed(0)
    steps = 3
    cfg = load_plus_config(Path(__file__).resolve().parents[1] / "configs/model/sam2act_plus_cpu.yaml",
                           ["memory.dropout=0.0", "mvt.dropout=0.0"])
    plus = build_sam2act_plus(cfg).train()
    plus.freeze_for_stage2()
    opt = torch.optim.AdamW(plus.stage2_parameters(), lr=2e-3)
    gen = torch.Generator().manual_seed(1)
    # The frozen network is untrained, so the memory's signal starts weak: the coarse upsampler first learns the
    # 50/50 split at the later steps; the memory had not broken that symmetry after 220 steps, it has after 500.
    for _ in range(500):
        loss, _ = plus.forward_window(point_cloud_windows(torch.randint(2, (4,), generator=gen), steps))
        opt.zero_grad()
        loss.backward()
        opt.step()

    plus.eval()
    cues = torch.arange(2).repeat(8)
    window = point_cloud_windows(cues, steps)
    last = {k: v[:, -1] for k, v in window.items()}
    with torch.no_grad():
        memoryless = plus.policy.normalizer.to_world(plus.policy.forward_coarse(last).point_cube)
        plus.bank.clear()
        for t in range(steps):
            out = plus.forward_coarse({k: v[:, t] for k, v in window.items()})
        with_memory = plus.policy.normalizer.to_world(out.point_cube)

    def accuracy(points: torch.Tensor) -> float:
        return (torch.cdist(points, BLOB_CENTRES).argmin(-1) == cues).float().mean().item()

    assert accuracy(memoryless) <= 0.5
    assert accuracy(with_memory) > 0.95
