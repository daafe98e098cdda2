"""Colosseum perturbations without a simulator: names and applicability, per-task configs, per-episode draws,
the procedural texture library, and the Colosseum table math of eval/colosseum_table.py."""
from __future__ import annotations

import math
from pathlib import Path

import cv2
import gymnasium as gym
import numpy as np
import pytest
import yaml

import tasks.envs  # noqa: F401  (registers the task pack)
from eval.colosseum_table import colosseum_table, markdown, overall_change_pct
from tasks.perturbations import (COLOR_LIBRARY, FACTORS, NUM_TEXTURES, SETTINGS, FactorNotApplicable,
                                 applicable_factors, draw_episode, load_task_config, make_texture, texture_path)
from tasks.perturbations.config import CONFIG_DIR, config_name
from tasks.perturbations.scene import ScenePerturbation
from tasks.perturbations.textures import CACHE_ENV_VAR


# ---------------------------------------------------------------------- names, applicability, configs
def test_fourteen_factors_plus_all_and_none():
    assert len(FACTORS) == 14 and len(set(FACTORS)) == 14
    assert SETTINGS == ("none", *FACTORS, "all")


@pytest.mark.parametrize("bad", ["fog", ["light_color", "Light_Color"], ["none", "mo_color"], [3]])
def test_unknown_or_mixed_names_raise_and_list_the_valid_factors(bad):
    with pytest.raises(ValueError) as info:
        gym.make("PutBlockBack-v1", obs_mode="none", render_backend="none", perturbation=bad)
    message = str(info.value)
    assert "light_color" in message or "cannot be combined" in message


def test_every_factor_applies_to_every_memorybench_task():
    for env_id in tasks.MEMORYBENCH_TASKS:
        assert applicable_factors(env_id) == FACTORS
        assert (CONFIG_DIR / f"{config_name(env_id)}.yaml").is_file()


def _config_copy(tmp_path: Path, env_id: str, **changes) -> Path:
    data = yaml.safe_load((CONFIG_DIR / f"{config_name(env_id)}.yaml").read_text())
    data.update(changes)
    path = tmp_path / "custom.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_factor_that_does_not_apply_is_an_error_and_all_skips_it(tmp_path):
    path = _config_copy(tmp_path, "PutBlockBack-v1", receiving={"objects": []},
                        not_applicable={"object_mass": "the block is glued down"})
    with pytest.raises(FactorNotApplicable, match="ro_color.*no receiving objects"):
        gym.make("PutBlockBack-v1", obs_mode="none", render_backend="none", perturbation="ro_color",
                 perturbation_config=str(path))
    with pytest.raises(FactorNotApplicable, match="glued down"):
        ScenePerturbation.for_env("PutBlockBack-v1", ["light_color", "object_mass"], path)
    factors = ScenePerturbation.for_env("PutBlockBack-v1", "all", path).factors
    assert set(FACTORS) - set(factors) == {"ro_color", "ro_texture", "ro_size", "object_mass"}


@pytest.mark.parametrize("changes, match", [
    (dict(manipulated={"objects": ["block"], "size": [0.3, 1.0]}), "0.5 <= low"),
    (dict(lights=[0, 1]), "unknown config key"),
    (dict(not_applicable={"fog": "no"}), "unknown factor"),
    (dict(task="ReopenDrawer-v1"), "configures task"),
    (dict(distractor={"areas": [[0.3, 0.35, 0.0, 0.3]], "half_size": [0.015, 0.035]}), "narrower than 0.060 m"),
])
def test_config_errors_name_the_problem(tmp_path, changes, match):
    with pytest.raises(ValueError, match=match):
        load_task_config("PutBlockBack-v1", _config_copy(tmp_path, "PutBlockBack-v1", **changes))


# ---------------------------------------------------------------------- per-episode draws
@pytest.fixture(scope="module", params=tasks.MEMORYBENCH_TASKS)
def config(request):
    return load_task_config(request.param)


def _values(draw) -> dict:
    return {k: v for k, v in vars(draw).items() if k != "factors" and v not in (None, {}, ())}


def test_same_key_same_draw_and_seeds_differ(config):
    for factor in FACTORS:
        first = _values(draw_episode(config, (factor,), seed=7))
        assert first, f"{factor} drew nothing"
        assert first == _values(draw_episode(config, (factor,), seed=7))
        others = [_values(draw_episode(config, (factor,), seed=s)) for s in range(8, 14)]
        assert any(o != first for o in others), f"{factor} draws the same for every seed"
        assert _values(draw_episode(config, (factor,), seed=7, reset_index=1)) != first, "unseeded resets redraw"


def test_a_factor_draws_the_same_alone_and_within_all(config):
    together = draw_episode(config, FACTORS, seed=3)
    merged: dict = {}
    for factor in FACTORS:
        for key, value in _values(draw_episode(config, (factor,), seed=3)).items():
            merged[key] = {**merged[key], **value} if isinstance(value, dict) and key in merged else value
    assert merged == _values(together)


def test_draws_stay_in_the_configured_ranges(config):
    mo, ro = config.manipulated, config.receiving
    for seed in range(30):
        d = draw_episode(config, FACTORS, seed)
        assert set(d.scales) == set(mo.objects) | set(ro.objects)
        for name, scale in d.scales.items():
            lo, hi = (mo if name in mo.objects else ro).size
            assert lo <= scale <= hi
        if mo.same:
            assert len({d.scales[n] for n in mo.objects}) == 1 and len({d.colors[n] for n in mo.objects}) == 1
            assert len({d.textures[n] for n in mo.objects}) == 1
        assert all(config.object_mass[0] <= m <= config.object_mass[1] for m in d.masses.values())
        assert 0.75 <= d.friction <= 1.0
        assert all(0.0 <= c <= 0.5 for c in d.light_color) and all(0.25 <= c <= 1.0 for c in d.table_color)
        assert set(d.colors.values()) <= set(COLOR_LIBRARY.values())
        assert all(0 <= t < NUM_TEXTURES for t in [*d.textures.values(), d.table_texture, d.background_texture])
        assert set(d.camera_offsets) == {"front", "left_shoulder", "right_shoulder"}
        for offset in d.camera_offsets.values():
            assert max(map(abs, offset.position)) <= 0.10 and max(map(abs, offset.euler)) <= 0.05


def test_distractors_are_two_per_area_inside_it_and_apart(config):
    areas, gap = config.distractor.areas, config.distractor.min_gap
    shapes = set()
    for seed in range(40):
        specs = draw_episode(config, ("distractor",), seed).distractors
        assert len(specs) == 2 * len(areas)
        for i, spec in enumerate(specs):
            x0, x1, y0, y1 = areas[i // 2]
            r = spec.footprint_radius
            assert x0 + r <= spec.xy[0] <= x1 - r and y0 + r <= spec.xy[1] <= y1 - r
            shapes.add(spec.shape)
            for other in specs[:i]:
                assert math.dist(spec.xy, other.xy) >= r + other.footprint_radius + gap - 1e-9
    assert shapes == {"box", "sphere", "cylinder", "capsule"}


def test_a_distractor_wider_than_its_area_is_scaled_down_to_fit_and_one_that_fits_is_kept():
    """BasketballInHoop's areas are 0.10 m across, and a capsule near half_size's top spans 0.12 m: drawing
    seed 1,000,003's distractors raised before."""
    from tasks.perturbations.sampling import DistractorSpec, _fit

    area = (0.36, 0.46, 0.02, 0.36)
    capsule = DistractorSpec("capsule", (0.025, 0.036), (0.1, 0.2, 0.3), (0.0, 0.0), 0.5)
    fitted = _fit(capsule, area)
    assert fitted.footprint_radius == pytest.approx(0.05) and (fitted.shape, fitted.color, fitted.yaw) == \
        (capsule.shape, capsule.color, capsule.yaw)
    assert np.allclose(np.divide(fitted.dims, capsule.dims), 0.05 / 0.061), "the shape's proportions kept"
    small = DistractorSpec("box", (0.02, 0.03, 0.02), (0.1, 0.2, 0.3), (0.0, 0.0), 0.5)
    assert _fit(small, area) is small, "no change, no draw: every distractor that fitted is drawn as before"
    config = load_task_config("BasketballInHoop-v1")
    widest = 0.0
    for seed in range(1_000_000, 1_000_040):
        for i, spec in enumerate(draw_episode(config, ("distractor",), seed).distractors):
            x0, x1, y0, y1 = config.distractor.areas[i // 2]
            r = spec.footprint_radius
            assert x0 + r - 1e-9 <= spec.xy[0] <= x1 - r + 1e-9 and y0 + r - 1e-9 <= spec.xy[1] <= y1 - r + 1e-9
            widest = max(widest, r)
    assert widest == pytest.approx(0.05), "some distractor was scaled to the areas' 0.10 m"


# ---------------------------------------------------------------------- textures
def test_texture_library_has_at_least_50_distinct_deterministic_textures():
    assert NUM_TEXTURES >= 50
    images = np.stack([make_texture(i, 64) for i in range(NUM_TEXTURES)]).astype(float)
    assert images.std(axis=(1, 2)).max(axis=-1).min() > 10, "a texture is nearly flat"
    small = np.stack([cv2.resize(image, (32, 32), interpolation=cv2.INTER_AREA) for image in images])
    distance = np.abs(small[:, None] - small[None]).mean(axis=(2, 3, 4))
    np.fill_diagonal(distance, np.inf)
    assert distance.min() > 5, "two textures look the same"
    assert np.array_equal(make_texture(17, 64), make_texture(17, 64))
    with pytest.raises(ValueError, match=f"0..{NUM_TEXTURES - 1}"):
        make_texture(NUM_TEXTURES)


def test_textures_are_cached_as_png_under_the_override_dir(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV_VAR, str(tmp_path))
    path = texture_path(5)
    tiled = texture_path(5, repeat=2)
    assert path.parent == tmp_path and sorted(p.name for p in tmp_path.iterdir()) == sorted([path.name, tiled.name])
    image = cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)
    assert np.array_equal(image, make_texture(5))
    assert np.array_equal(cv2.cvtColor(cv2.imread(str(tiled)), cv2.COLOR_BGR2RGB), np.tile(image, (2, 2, 1)))
    mtime = path.stat().st_mtime_ns
    assert texture_path(5) == path and path.stat().st_mtime_ns == mtime, "a cached texture is reused"


# ---------------------------------------------------------------------- eval/colosseum_table.py
def test_colosseum_table_math():
    results = {
        "A": {"none": 0.8, "light_color": 0.6, "distractor": 1.0, "all": 0.2},
        "B": {"none": 0.5, "light_color": {0: True, 1: False, 2: False, 3: False}, "all": 0.0},
        "C": {"none": 0.0, "light_color": 0.2},
    }
    rows = {row.setting: row for row in colosseum_table(results)}
    assert list(rows) == ["none", "light_color", "distractor", "all"], "Colosseum order, absent settings skipped"
    light = rows["light_color"]
    assert light.success == pytest.approx({"A": 0.6, "B": 0.25, "C": 0.2})
    assert light.change_pct == pytest.approx({"A": -25.0, "B": -50.0})
    assert light.mean_change_pct == pytest.approx(-37.5), "mean of per-task changes"
    assert light.mean_success == pytest.approx((0.6 + 0.25 + 0.2) / 3)
    assert light.excluded == ("C",)
    assert rows["distractor"].success == {"A": 1.0}, "average only over the tasks where the factor applies"
    assert rows["distractor"].mean_change_pct == pytest.approx(25.0), "signed: a factor may raise success"
    assert overall_change_pct(list(rows.values())) == pytest.approx((-37.5 + 25.0) / 2), "none/all not counted"
    table = markdown(list(rows.values()), ["A", "B", "C"])
    assert "| distractor | 100.0% (+25.0%) | n/a | n/a | 100.0% | +25.0% |" in table
    with pytest.raises(ValueError, match="baseline"):
        colosseum_table({"A": {"light_color": 0.5}})
    with pytest.raises(ValueError, match="outside"):
        colosseum_table({"A": {"none": 1.5}})
