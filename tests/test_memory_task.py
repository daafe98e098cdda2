"""Synthetic memory task: the answer was shown only at the first step of a window.

Each view sees a cue (one of K cells lit) at step 0, distractor cues at the middle steps and a blank image at
the last step; the target heatmap peak is always the step-0 cue. The last observations of all windows are
identical, so a memoryless model gives every window the same last-step heatmap and scores exactly chance,
while the memory path (encoder -> per-view bank -> memory attention) has to carry the cue across the window.
"""
import torch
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
