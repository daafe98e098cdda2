"""ManiSkill's own trajectory replay runs on a generated episode through ``python -m tasks.replay`` (a fresh process,
so only the wrapper can have registered the tasks), state only: the episode's env kwargs have no cameras."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_maniskill_replays_a_generated_episode_from_its_env_states(memorybench_demos, tmp_path):
    episodes = memorybench_demos / "ReopenDrawer-v1/episodes"
    for suffix in (".h5", ".json"):  # a copy: the replay must not touch the shared demos
        shutil.copy(episodes / f"seed_0000000{suffix}", tmp_path)
    done = subprocess.run([sys.executable, "-m", "tasks.replay", f"traj_path={tmp_path / 'seed_0000000.h5'}",
                           "use_env_states=true"], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "Replayed 1 episodes, 1/1=100.00% demos saved" in done.stdout, done.stdout[-2000:]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["seed_0000000.h5", "seed_0000000.json"], "nothing written"
