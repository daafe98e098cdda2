"""A built keyframe replay (``sam2act_ms.data.replay.build_replay``) opened zero-copy, and the TorchRL buffers the
trainers sample from it: single transitions for stage 1 (chain states weighted against dense starts, tasks
uniform), windows of consecutive chain transitions for stage 2."""
from __future__ import annotations

import json
import logging
from pathlib import Path

import torch
from tensordict import TensorDict
from torchrl.data import TensorDictReplayBuffer, TensorStorage
from torchrl.data.replay_buffers.samplers import Sampler, SliceSampler

from sam2act_ms.data.replay import RECORD_NAME, REPLAY_FORMAT, STORAGE_NAME

log = logging.getLogger(__name__)

DEFAULT_CHAIN_FRACTION = 0.75


class WeightedSampler(Sampler):
    """Draws storage indices with replacement from fixed probabilities ``weights`` (N,), by the buffer's generator."""

    def __init__(self, weights: torch.Tensor):
        super().__init__()
        self.weights = weights.double()

    def sample(self, storage, batch_size: int) -> tuple[torch.Tensor, dict]:
        if len(storage) != len(self.weights):
            raise ValueError(f"WeightedSampler has {len(self.weights)} weights for a storage of {len(storage)}")
        return torch.multinomial(self.weights, batch_size, replacement=True, generator=self._rng), {}

    def _empty(self) -> None:
        pass

    def dumps(self, path) -> None:
        pass

    def loads(self, path) -> None:
        pass

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, state_dict: dict) -> None:
        pass


class KeyframeReplay:
    """A built replay, opened zero-copy (every DDP rank opens the same files read-only)."""

    def __init__(self, path: str | Path):
        path = Path(path)
        record_path = path / RECORD_NAME
        if not record_path.exists():
            raise FileNotFoundError(f"{path} is not a built replay (no {RECORD_NAME}); run build_replay first")
        self.path = path
        self.record = json.loads(record_path.read_text())
        if self.record.get("format") != REPLAY_FORMAT:
            raise ValueError(f"{path}: replay format {self.record.get('format')}, this code reads {REPLAY_FORMAT}")
        self.transitions: TensorDict = TensorDict.load_memmap(path / STORAGE_NAME)
        self.chain: TensorDict = self.transitions[: self.record["num_chain"]]

    @property
    def instructions(self) -> list[str]:
        return self.record["instructions"]

    @property
    def cameras(self) -> list[str]:
        return self.record["cameras"]

    @property
    def env_ids(self) -> list[str]:
        return [t["env_id"] for t in self.record["tasks"]]

    def __len__(self) -> int:
        return self.transitions.shape[0]

    def chain_lengths(self) -> list[int]:
        return [b - a for a, b in (e["chain"] for e in self.record["episodes"])]

    def transition_weights(self, chain_fraction: float | None = DEFAULT_CHAIN_FRACTION,
                           task_uniform: bool = True) -> torch.Tensor:
        """(N,) probability of drawing each transition.

        ``task_uniform``: every task is drawn equally often (the paper's ``task_uniform``), whatever its number of
        transitions. ``chain_fraction``: the share of keyframe-chain transitions within each task, the states
        evaluation observes (PerAct / RVT add, from every start frame, the rest of its chain: about 0.8 of their
        data for these demos); None: no reweighting, chains and dense starts as stored.
        """
        if chain_fraction is not None and not 0.0 < chain_fraction <= 1.0:
            raise ValueError(f"chain_fraction must be in (0, 1] or None, got {chain_fraction}")
        n = len(self)
        task = self.transitions["task"].clone()
        in_chain = torch.arange(n) < self.record["num_chain"]
        weights = torch.ones(n, dtype=torch.float64)
        for t in task.unique().tolist():
            of_task = task == t
            if chain_fraction is not None:
                chain, starts = of_task & in_chain, of_task & ~in_chain
                share = chain_fraction if starts.any() else 1.0
                weights[chain] = share / chain.sum()
                weights[starts] = (1.0 - share) / starts.sum().clamp(min=1)
            else:
                weights[of_task] = 1.0 / of_task.sum()
            if not task_uniform:
                weights[of_task] *= of_task.sum() / n
        return weights / weights.sum()

    def transition_buffer(self, batch_size: int, generator: torch.Generator,
                          chain_fraction: float | None = DEFAULT_CHAIN_FRACTION,
                          task_uniform: bool = True) -> TensorDictReplayBuffer:
        """Stage 1: ``batch_size`` transitions drawn with replacement by ``generator`` (seed it per rank), with the
        probabilities of ``transition_weights``."""
        sampler = WeightedSampler(self.transition_weights(chain_fraction, task_uniform))
        buffer = TensorDictReplayBuffer(storage=TensorStorage(self.transitions), sampler=sampler,
                                        batch_size=batch_size)
        buffer.set_rng(generator)
        return buffer

    def window_buffer(self, window: int, num_windows: int, generator: torch.Generator) -> TensorDictReplayBuffer:
        """Stage 2: ``num_windows`` windows of ``window`` consecutive chain transitions of one episode each.

        A sample is flat ``(num_windows * window,)``, window after window; ``sample.reshape(num_windows, window)``.
        The episode is drawn uniformly, then the window's start uniformly within its chain.
        """
        shortest = min(self.chain_lengths())
        if window < 1 or window > max(self.chain_lengths()):
            raise ValueError(f"window={window} must be in 1..{max(self.chain_lengths())} (the longest keyframe chain)")
        if window > shortest:
            log.warning("window %d is longer than the shortest keyframe chain (%d): such episodes are never sampled",
                        window, shortest)
        sampler = SliceSampler(slice_len=window, traj_key="episode", strict_length=True, cache_values=True)
        buffer = TensorDictReplayBuffer(storage=TensorStorage(self.chain), sampler=sampler,
                                        batch_size=window * num_windows)
        buffer.set_rng(generator)
        return buffer


__all__ = ["DEFAULT_CHAIN_FRACTION", "KeyframeReplay", "WeightedSampler"]
