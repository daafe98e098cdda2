"""The published Colosseum result (``python -m eval.colosseum results=<eval out> out=FILE.json``), its plan and weights
checks, the paper's transcribed numbers, and ``scripts/colosseum.sh``'s check of its task names. Synthetic
``python -m eval`` results.json folders: no rollouts."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import pytest

from eval import colosseum, colosseum_paper
from eval.colosseum_plan import check_suite_tasks, evaluation_plan, reusable_weights
from eval.colosseum_result import change_of_task_means, write_result
from eval.records import RESULTS_FORMAT_VERSION
from sam2act_ms.data.task_ids import COLOSSEUM_TASKS
from sam2act_ms.utils.cli import InputError

REPO = Path(__file__).resolve().parents[1]
PAPER_TEX = Path("/work/shared/reference/sam2act-paper.tex")
CHECKPOINT = {"path": "/weights/sam2act.safetensors", "stage": "stage1", "step": 100, "saved_at": 1.0}
# suite order: BasketballInHoop-v1, CloseBox-v1, OpenDrawer-v1; ro_color applies to BasketballInHoop only
RATES = {
    "OpenDrawer-v1": {"none": 0.8, "light_color": 0.6, "all": 0.2},
    "BasketballInHoop-v1": {"none": 0.5, "light_color": 0.25, "ro_color": 1.0, "all": 0.0},
    "CloseBox-v1": {"none": 0.0, "light_color": 0.2, "all": 0.0},
}


def write_eval(root: Path, rates: dict[str, dict[str, float]], episodes: int = 4,
               checkpoint: dict | None = None) -> Path:
    """``<root>/<setting>/results.json`` as ``python -m eval out=root`` writes them."""
    settings = sorted({s for per_task in rates.values() for s in per_task})
    for setting in settings:
        tasks = {t: {"episodes": episodes, "success_rate": r[setting]} for t, r in rates.items() if setting in r}
        rows = {t: [{"seed": 1_000_000 + i} for i in range(episodes)] for t in tasks}
        path = root / setting / "results.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"format_version": RESULTS_FORMAT_VERSION, "checkpoint": checkpoint or CHECKPOINT,
                                    "setting": setting, "tasks": tasks, "episodes": rows}))
    return root


@pytest.fixture(autouse=True)
def known_code(monkeypatch):
    """A fixed code state (no git call from the tests)."""
    from sam2act_ms.utils import provenance

    monkeypatch.setattr(provenance, "code_state", lambda: {"commit": "a" * 40, "dirty": False})


def test_the_result_has_the_schema_and_the_documented_averaging(tmp_path, capsys):
    root = write_eval(tmp_path / "eval", RATES)
    write_eval(tmp_path / "random", {t: {"none": 0.0} for t in RATES}, episodes=2,
               checkpoint={"path": "random", "stage": "baseline", "step": 0, "saved_at": None})
    written = tmp_path / "results" / "colosseum_cpu.json"
    assert colosseum.main([f"results={root}", f"out={written}", f"random={tmp_path / 'random'}",
                           "minutes.demos=1.5", "minutes.train=20", "minutes.eval=33.25"]) == 0
    result = json.loads(written.read_text())
    assert {"tasks", "success", "episodes", "factor_change", "overall_change", "none_mean", "commit",
            "minutes"} <= set(result)
    assert set(result) - {"tasks", "success", "episodes", "factor_change", "overall_change", "none_mean", "commit",
                          "minutes"} == {"random_none", "change_of_task_means", "paper", "curves", "provenance"}
    tasks = ["BasketballInHoop-v1", "CloseBox-v1", "OpenDrawer-v1"]
    assert result["tasks"] == tasks, "the suite's order"
    assert result["success"]["BasketballInHoop-v1"] == {"none": 0.5, "ro_color": 1.0, "light_color": 0.25,
                                                        "all": 0.0}
    assert list(result["success"]["BasketballInHoop-v1"]) == ["none", "ro_color", "light_color", "all"]
    assert result["episodes"] == {t: {s: 4 for s in RATES[t]} for t in tasks}
    # per task change vs its none, averaged over the tasks where the factor applies and the baseline is not 0
    assert result["factor_change"] == {"ro_color": 100.0, "light_color": -37.5, "all": -87.5}
    assert result["overall_change"] == pytest.approx((100.0 - 37.5) / 2), "the factors only, all not counted"
    assert result["none_mean"] == pytest.approx((0.8 + 0.5 + 0.0) / 3, abs=1e-4)
    assert result["commit"] == "a" * 40 and result["provenance"]["code"]["commit_is_of"] == "writing"
    assert result["minutes"] == {"demos": 1.5, "train": 20.0, "eval": 33.2}
    assert result["random_none"] == {t: 0.0 for t in tasks}
    assert result["curves"] == {}, "a checkpoint without published weights has no recorded curves"
    light = result["change_of_task_means"]["factor_change"]["light_color"]
    assert light == pytest.approx(100 * ((0.6 + 0.25 + 0.2) / 3 - 1.3 / 3) / (1.3 / 3), abs=0.01), "the paper's way"
    assert result["paper"]["no_variations"] == {"BasketballInHoop-v1": 100.0, "CloseBox-v1": 89.3,
                                                "OpenDrawer-v1": 94.7}
    assert result["paper"]["factor_change"]["rvt2"]["all"] == -77.9
    assert result["provenance"]["test_seeds"] == [1_000_000, 1_000_003]
    md = written.with_suffix(".md").read_text()
    assert "| light_color | 25.0% (-50.0%) | 20.0% (n/a) | 60.0% (-25.0%) | 35.0% | -37.5% |" in md
    assert "| OpenDrawer-v1 | 80.0 (4) | 94.7 | 0.0 |" in md, "ours beside the paper's No Variations"
    assert "| light_color | -37.5 | -19.2 | +4.5 | -15.6 |" in md
    picture = cv2.imread(str(written.with_suffix(".png")))
    assert picture is not None and picture.ndim == 3 and min(picture.shape[:2]) > 100
    assert "| ro_color |" in capsys.readouterr().out
    assert sorted(p.name for p in written.parent.iterdir()) == ["colosseum_cpu.json", "colosseum_cpu.md",
                                                               "colosseum_cpu.png"], "no temporary file left"


def test_the_readme_gets_the_short_table_between_its_markers_and_nothing_else(tmp_path):
    root = write_eval(tmp_path / "eval", RATES)
    write_eval(tmp_path / "random", {t: {"none": 0.0} for t in RATES}, episodes=2,
               checkpoint={"path": "random", "stage": "baseline", "step": 0, "saved_at": None})
    readme = tmp_path / "README.md"
    readme.write_text("# Title\n\nText.\n<!-- colosseum-table:start -->\nold\n<!-- colosseum-table:end -->\nMore.\n")
    written = tmp_path / "results" / "colosseum_cpu.json"
    assert colosseum.main([f"results={root}", f"out={written}", f"random={tmp_path / 'random'}",
                           f"readme={readme}"]) == 0
    text = readme.read_text()
    assert text.startswith("# Title\n\nText.\n<!-- colosseum-table:start -->\n| task | none % (paper) |")
    assert text.endswith("<!-- colosseum-table:end -->\nMore.\n") and "old" not in text
    assert "| OpenDrawer | 80 (94.7) | 60 | light_color 60 | 20 | 0 |" in text
    assert "| CloseBox | 0 (89.3) | 20 | light_color 20 | 0 | 0 |" in text
    assert "| BasketballInHoop | 50 (100.0) | 62 | light_color 25 | 0 | 0 |" in text, "the mean of its 2 factors"
    assert "| **mean** | **43** (94.7) |" in text
    assert "the paper's SAM2Act -4.3 % and RVT-2 -19.5 %" in text

    unmarked = tmp_path / "UNMARKED.md"
    unmarked.write_text("# No markers\n")
    again = tmp_path / "again" / "colosseum_cpu.json"
    with pytest.raises(SystemExit) as exit_info:
        colosseum.main([f"results={root}", f"out={again}", f"readme={unmarked}"])
    assert exit_info.value.code == 2 and not again.parent.exists(), "refused before anything is written"
    assert unmarked.read_text() == "# No markers\n"


def test_the_learning_curves_the_weights_record_go_into_the_result_its_table_and_a_picture(tmp_path):
    weights = tmp_path / "weights" / "sam2act.safetensors"
    weights.parent.mkdir()
    curve = [[1000, {"fine_cm_median": 6.0, "within_2cm": 0.1, "gripper_acc": 0.8}],
             [2000, {"fine_cm_median": 1.52, "within_2cm": 0.625, "gripper_acc": 0.9}]]
    weights.with_suffix(".json").write_text(json.dumps({
        "sha256": "f" * 64, "step": 2000, "code": {"training": {"commit": "c" * 40, "dirty": False}},
        "curves": {"OpenDrawer-v1": curve, "CloseBox-v1": curve[:1], "Elsewhere-v1": curve}}))
    # python -m eval records the weights' sha256, not their path: the writer is told which file was evaluated
    evaluated = {k: v for k, v in CHECKPOINT.items() if k != "path"} | {"sha256": "f" * 64}
    root = write_eval(tmp_path / "eval", RATES, checkpoint=evaluated)
    written = tmp_path / "colosseum_cpu.json"
    assert write_result(root, written)["commit"] == "a" * 40, "without the weights: the writing commit"
    result = write_result(root, written, weights=weights)
    assert result["curves"] == {"CloseBox-v1": curve[:1], "OpenDrawer-v1": curve}, "the result's tasks, suite order"
    assert result["commit"] == "c" * 40, "the training's"
    md = written.with_suffix(".md").read_text()
    assert "| OpenDrawer-v1 | 2000 | 1.5 | 62.5 % | 90.0 % |" in md and "| CloseBox-v1 | 1000 | 6.0 | 10.0 % |" in md
    picture = cv2.imread(str(tmp_path / "colosseum_cpu_curves.png"))
    assert picture is not None and min(picture.shape[:2]) > 100
    assert "Policy trained at commit ccccccc;" in md, "a clean training tree says nothing more"
    record = json.loads(weights.with_suffix(".json").read_text())
    record["code"]["training"]["dirty"] = True
    weights.with_suffix(".json").write_text(json.dumps(record))
    write_result(root, written, weights=weights)
    assert "Policy trained at commit ccccccc (the training tree had uncommitted or untracked files);" in \
        written.with_suffix(".md").read_text()
    record["sha256"] = "e" * 64
    weights.with_suffix(".json").write_text(json.dumps(record))
    with pytest.raises(InputError, match="but the evaluations ran f+: name the weights that were evaluated"):
        write_result(root, written, weights=weights)
    with pytest.raises(InputError, match="not published weights"):
        write_result(root, written, weights=tmp_path / "missing.safetensors")


def test_the_writer_refuses_a_factor_that_does_not_apply_and_names_it(tmp_path, capsys):
    root = write_eval(tmp_path / "eval", {"OpenDrawer-v1": {"none": 0.5, "mo_texture": 0.5}})
    with pytest.raises(SystemExit) as info:
        colosseum.main([f"results={root}", f"out={tmp_path / 'out' / 'result.json'}"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "OpenDrawer-v1" in err and "mo_texture" in err and "do not apply" in err
    assert not (tmp_path / "out").exists()


def test_the_writer_refuses_no_episodes_and_mixed_checkpoints(tmp_path):
    empty = write_eval(tmp_path / "empty", {"OpenDrawer-v1": {"none": 0.5}}, episodes=0)
    with pytest.raises(InputError, match=r"OpenDrawer-v1 under 'none' has 0 episodes"):
        write_result(empty, tmp_path / "result.json")
    mixed = write_eval(tmp_path / "mixed", {"OpenDrawer-v1": {"none": 0.5}})
    write_eval(mixed, {"OpenDrawer-v1": {"light_color": 0.5}}, checkpoint={**CHECKPOINT, "step": 200})
    with pytest.raises(InputError, match="different checkpoints"):
        write_result(mixed, tmp_path / "result.json")
    assert not list(tmp_path.glob("result*"))


def test_the_plan_lists_each_setting_with_the_tasks_it_applies_to():
    plan = dict(evaluation_plan(["OpenDrawer-v1", "BasketballInHoop-v1"]))
    assert list(plan)[0] == "none" and list(plan)[-1] == "all"
    assert plan["none"] == plan["all"] == plan["light_color"] == ["OpenDrawer-v1", "BasketballInHoop-v1"]
    assert plan["ro_color"] == plan["mo_texture"] == ["BasketballInHoop-v1"], "not on OpenDrawer"
    assert "object_mass" not in dict(evaluation_plan(["OpenDrawer-v1"])), "an articulated object"
    assert evaluation_plan(["OpenDrawer-v1"], ["none", "light_color"]) == [
        ("none", ["OpenDrawer-v1"]), ("light_color", ["OpenDrawer-v1"])]
    with pytest.raises(InputError, match="mo_texture applies to none of OpenDrawer-v1"):
        evaluation_plan(["OpenDrawer-v1"], ["mo_texture"])
    with pytest.raises(InputError, match="'PutBlockBack-v1' is not a task of The Colosseum suite"):
        check_suite_tasks(["PutBlockBack-v1"])


def test_minutes_are_all_three_phases_or_none():
    minutes = colosseum.PhaseMinutes(demos=1.0, train=2.5, eval=3.0)
    assert colosseum.ColosseumConfig(minutes=minutes).phase_minutes() == {"demos": 1.0, "train": 2.5, "eval": 3.0}
    assert colosseum.ColosseumConfig().phase_minutes() is None
    with pytest.raises(InputError, match="minutes lacks eval"):
        colosseum.ColosseumConfig(minutes=colosseum.PhaseMinutes(demos=1.0, train=2.0)).phase_minutes()
    with pytest.raises(InputError, match="minutes.demos must be >= 0"):
        colosseum.ColosseumConfig(minutes=colosseum.PhaseMinutes(demos=-1.0, train=2.0, eval=3.0)).phase_minutes()
    with pytest.raises(InputError, match="minutes.eval=inf is not a number of minutes"):
        colosseum.ColosseumConfig(minutes=colosseum.PhaseMinutes(demos=1.0, train=2.0, eval=float("inf"))
                                  ).phase_minutes()


def test_published_weights_are_reused_only_for_the_same_tasks_sizes_training_code_and_demos(tmp_path, monkeypatch):
    import torch

    from sam2act_ms.models.published import write_published
    from sam2act_ms.utils import provenance
    from tasks.generation import version

    tasks = ["OpenDrawer-v1", "CloseBox-v1"]
    weights = tmp_path / "sam2act.safetensors"
    state = {"format_version": 1, "model": {"w": torch.zeros(2)}, "stage": "stage1", "step": 50, "model_config": {},
             "config": {"data": {"tasks": tasks, "episodes_per_task": 20}, "run": {"steps": 50},
                        "augment": {"yaw_range_deg": 0.0}}}
    trained_by = {"commit": "a" * 40, "dirty": False}
    write_published(state, weights, {"code": {"training": trained_by},
                                     "demonstrator_versions": {t: [f"v-{t}"] for t in tasks}})
    changes: dict[str, list[str] | None] = {}  # first path of a CODE_PARTS part -> what changed_code answers
    monkeypatch.setattr(provenance, "changed_code", lambda commit, paths: changes.get(paths[0], []))
    monkeypatch.setattr(version, "demonstrator_version", lambda task, perturbed=False: f"v-{task}")
    assert reusable_weights(weights, tasks, 50, 20, 0) is None, "a later commit that changed neither model nor trainer"
    assert "data.tasks" in reusable_weights(weights, tasks[::-1], 50, 20, 0)
    assert "run.steps=50, not 60" in reusable_weights(weights, tasks, 60, 20, 0)
    assert "data.episodes_per_task" in reusable_weights(weights, tasks, 50, 10, 0)
    assert "augment.yaw_range_deg=0.0, not 45.0" in reusable_weights(weights, tasks, 50, 20, 45)
    assert "does not exist" in reusable_weights(tmp_path / "none.safetensors", tasks, 50, 20, 0)
    changes["trainer"] = ["trainer/stage1.py"]
    assert "commit aaaaaaa; its trainer code changed since: trainer/stage1.py" in reusable_weights(weights, tasks, 50, 20, 0)
    changes["trainer"], changes["sam2act_ms/models"] = [], None
    assert "not in this clone's history" in reusable_weights(weights, tasks, 50, 20, 0)
    changes.clear()
    monkeypatch.setattr(version, "demonstrator_version", lambda task, perturbed=False: "v-new")
    assert "OpenDrawer-v1 demos of demonstrator version ['v-OpenDrawer-v1'], not today's v-new" in \
        reusable_weights(weights, tasks, 50, 20, 0)
    monkeypatch.setattr(version, "demonstrator_version", lambda task, perturbed=False: f"v-{task}")
    write_published(state, weights, {"code": {"training": {**trained_by, "dirty": True}},
                                     "demonstrator_versions": {t: [f"v-{t}"] for t in tasks}})
    assert "differed from commit aaaaaaa" in reusable_weights(weights, tasks, 50, 20, 0)
    write_published(state, weights, {"code": {"training": None}})
    assert "does not record the code" in reusable_weights(weights, tasks, 50, 20, 0)


def test_the_paper_numbers_are_the_tex_tables_and_their_arithmetic():
    assert set(COLOSSEUM_TASKS) <= set(colosseum_paper.ENV_IDS.values()), "every suite task is a paper task"
    assert all(len(row) == len(colosseum_paper.APPENDIX_COLUMNS) for row in colosseum_paper.APPENDIX.values())
    for method, changes in colosseum_paper.FACTOR_CHANGE.items():
        assert tuple(changes) == colosseum_paper.COLUMNS
        mean = sum(changes.values()) / len(changes)
        assert abs(mean - colosseum_paper.AVERAGE_CHANGE[method]) < 0.2, "Average: the mean of its 13 columns"
    columns = colosseum_paper.APPENDIX_COLUMNS
    appendix = {name: dict(zip(columns, row)) for name, row in colosseum_paper.APPENDIX.items()}
    appendix = {name: {s: v for s, v in row.items() if v is not None} for name, row in appendix.items()}
    assert change_of_task_means(appendix, "mo_color") == pytest.approx(-1.1, abs=0.05)
    assert change_of_task_means(appendix, "all") == pytest.approx(-58.4, abs=0.05)
    if not PAPER_TEX.is_file():
        pytest.skip(f"{PAPER_TEX} is not on this machine")
    tex = PAPER_TEX.read_text()
    table = tex[tex.index("Full Results of SAM2Act for Various Perturbations"):
                tex.index(r"\label{appendix_tab:colosseum_full}")]
    for name, row in colosseum_paper.APPENDIX.items():
        line = next(t for t in table.splitlines() if t.strip().startswith(name.replace("_", r"\_") + " "))
        cells = [c.strip() for c in line.split("&")[1:]]
        printed = [None if c.startswith("–") else float(c.split("$")[0]) for c in cells]
        assert printed == list(row), name


def test_the_script_refuses_a_bad_task_name_before_any_work(tmp_path):
    env = {**os.environ, "PY": sys.executable, "COLOSSEUM_TASKS": "OpenDrawer-v1 NoSuchTask-v1",
           "COLOSSEUM_DATA": str(tmp_path / "data"), "COLOSSEUM_OUT": str(tmp_path / "runs"),
           "COLOSSEUM_RESULT": str(tmp_path / "results" / "colosseum_cpu.json"),
           "COLOSSEUM_WEIGHTS": str(tmp_path / "weights" / "sam2act.safetensors"), "COLOSSEUM_README": ""}
    done = subprocess.run(["bash", str(REPO / "scripts" / "colosseum.sh")], env=env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 2, done.stderr
    assert "'NoSuchTask-v1' is not a task of The Colosseum suite" in done.stderr
    assert "COLOSSEUM_TASKS='OpenDrawer-v1 NoSuchTask-v1'" in done.stderr
    assert list(tmp_path.iterdir()) == [], "nothing generated, trained or written"


def test_the_script_evaluates_only_weights_that_exist(tmp_path):
    weights = tmp_path / "weights" / "sam2act.safetensors"
    env = {**os.environ, "PY": sys.executable, "COLOSSEUM_TASKS": "OpenDrawer-v1", "COLOSSEUM_EVAL_ONLY": "1",
           "COLOSSEUM_DATA": str(tmp_path / "data"), "COLOSSEUM_OUT": str(tmp_path / "runs"),
           "COLOSSEUM_RESULT": str(tmp_path / "results" / "colosseum_cpu.json"), "COLOSSEUM_WEIGHTS": str(weights),
           "COLOSSEUM_README": ""}
    done = subprocess.run(["bash", str(REPO / "scripts" / "colosseum.sh")], env=env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 2, done.stderr
    assert f"COLOSSEUM_WEIGHTS='{weights}'" in done.stderr and "needs that file" in done.stderr
    assert not (tmp_path / "data").exists() and not (tmp_path / "results").exists(), "no demos, nothing written"
