"""Every test starts from the same global random state, so a tolerance that holds once holds in CI, and sees an
idle machine's load average, so that what the trainer says (``warn_if_cores_are_shared``) does not depend on what
else runs on the cores."""
import os
import random

import numpy as np
import pytest
import torch


@pytest.fixture(autouse=True)
def _seed_global_rngs():
    random.seed(0)
    np.random.seed(0)
    torch.manual_seed(0)


@pytest.fixture(autouse=True)
def _idle_load_average(monkeypatch):
    monkeypatch.setattr(os, "getloadavg", lambda: (0.0, 0.0, 0.0))


@pytest.fixture(scope="session")
def memorybench_demos(tmp_path_factory):
    """Real demos, small: 2 ReopenDrawer-v1 episodes and 1 PutBlockBack-v1 episode, 64^2 cameras, dense obs every
    20 states. -> the demos root (``<root>/<task>/episodes``)."""
    from tasks.generation.config import GenerateConfig
    from tasks.generation.episode import EpisodeGenerator
    from tasks.generation.run import generate

    root = tmp_path_factory.mktemp("memorybench_demos")
    for task, episodes in (("ReopenDrawer-v1", 2), ("PutBlockBack-v1", 1)):
        config = GenerateConfig(task=task, episodes=episodes, out=str(root), obs_every=20, image_size=64)
        summary = generate(config, EpisodeGenerator(config))
        assert summary["episodes_succeeded"] == episodes, summary
    return root
