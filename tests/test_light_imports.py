"""Training on existing demos needs no ManiSkill: the trainer imports neither it nor the task pack, also when it
checks its config and names an unknown task or missing demos (it knows the task ids from sam2act_ms.data.task_ids,
which this checks against the demonstrators the task pack registers)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
HEAVY = ("mani_skill", "sapien", "tasks", "mplib")


def _heavy_modules_after(code: str) -> list[str]:
    """The heavy top-level packages ``code`` (run in a fresh interpreter, in the repository) leaves imported."""
    probe = f"{code}\nimport json, sys\nprint(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}} & {set(HEAVY)!r})))"
    out = subprocess.run([sys.executable, "-c", probe], cwd=REPO, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_importing_the_trainer_imports_no_maniskill():
    assert _heavy_modules_after("import trainer.stage1, trainer.stage2") == []


def test_building_and_checking_a_stage_config_imports_no_maniskill(tmp_path):
    """Also on the error paths that name the known tasks (an unknown task, a task without demos)."""
    empty = tmp_path / "demos"
    empty.mkdir()
    code = f"""
import contextlib, io
from trainer.stage1 import main
from trainer.config import DataConfig
base = ["--config", {str(REPO / "configs/train/stage1_cpu.yaml")!r}, "run.dir={tmp_path / 'run'}",
        "data.replay={tmp_path / 'replay'}", "data.demos={empty}"]
for extra in (["data.tasks=[NoSuch-v1]"], ["data.tasks=[ReopenDrawer-v1]"]):
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            main(base + extra)
        except SystemExit as e:
            assert e.code == 2, (e.code, err.getvalue())
    assert ("unknown task 'NoSuch-v1'" in err.getvalue()) == (extra[0].endswith("NoSuch-v1]")), err.getvalue()
    assert "Traceback" not in err.getvalue(), err.getvalue()
assert DataConfig().tasks == ["ReopenDrawer-v1", "PutBlockBack-v1", "RearrangeBlock-v1"]
"""
    assert _heavy_modules_after(code) == []


def test_the_task_ids_are_the_registered_demonstrators():
    import tasks.envs  # noqa: F401  (registers the task pack)
    from sam2act_ms.data.task_ids import COLOSSEUM_TASKS, DEMONSTRATOR_TASKS, MEMORYBENCH_TASKS
    from tasks.solvers.registry import registered_demonstrators

    assert sorted(registered_demonstrators()) == list(DEMONSTRATOR_TASKS)
    assert tasks.MEMORYBENCH_TASKS is MEMORYBENCH_TASKS and tasks.COLOSSEUM_TASKS is COLOSSEUM_TASKS
    assert not hasattr(tasks, "TASKS") and not hasattr(tasks.colosseum, "TASKS")
