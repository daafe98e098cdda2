"""tasks.generate under a Colosseum perturbation: the factor reaches both the demo env and the camera env."""
from __future__ import annotations

import numpy as np
import pytest

from sam2act_ms.data.episode_file import episode_paths, load_episode
from tasks.generate import main
from tasks.generation.config import GenerateConfig
from tasks.generation.run import generate


def test_unknown_perturbation_is_rejected_with_the_valid_names(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["tasks=PutBlockBack-v1", f"out={tmp_path}", "perturbation=no_such_factor"])
    assert exit_info.value.code == 2
    assert "light_color" in capsys.readouterr().err
    assert not (tmp_path / "PutBlockBack-v1").exists()


@pytest.mark.render
def test_table_color_demo_keeps_the_motion_and_repaints_the_observations(tmp_path):
    common = dict(task="CloseLaptopLid-v1", episodes=1, obs_every=100_000, image_size=32)  # a short demo
    plain = generate(GenerateConfig(out=str(tmp_path / "none"), **common))
    painted = generate(GenerateConfig(out=str(tmp_path / "table_color"), perturbation=("table_color",), **common))
    assert plain["episodes_succeeded"] == painted["episodes_succeeded"] == 1
    assert painted["perturbation"] == ["table_color"] and plain["perturbation"] is None

    a, b = (load_episode(episode_paths(tmp_path / run / "CloseLaptopLid-v1", 0)["json"])
            for run in ("none", "table_color"))
    # A visual factor leaves the physics alone: the same actions, step for step.
    np.testing.assert_array_equal(a.trajectory.actions, b.trajectory.actions)
    rgb_a = a.observation(0)["sensor_data"]["front"]["rgb"].astype(float)
    rgb_b = b.observation(0)["sensor_data"]["front"]["rgb"].astype(float)
    assert np.abs(rgb_a - rgb_b).mean() > 5.0, "the table colour should show in the rendered front camera"
