"""The evaluations' files carry ``format_version`` (``eval.records.RESULTS_FORMAT_VERSION``): a committed episode
record of another version is run again, never reused; a ``results.json`` or ``offline.json`` of another version is
refused by the tables that read it, in one line that names the file and how to make it anew."""
from __future__ import annotations

import json

import pytest

from eval.colosseum_table import read_eval_reports
from eval.memorybench_rows import read_evaluation
from eval.records import RESULTS_FORMAT_VERSION, load_done
from sam2act_ms.utils.cli import InputError

CHECKPOINT = {"sha256": "ab" * 32, "stage": "stage1", "step": 3, "saved_at": "2026-12-21T12:00:00"}
RESULT = {"task": "ReopenDrawer-v1", "seed": 1_000_000, "variation": 0, "success": True, "keyframes": 7,
          "planning_failures": 0, "seconds": 12.5, "subgoals": {"success": True}, "steps": [],
          "closed_loop_decision": None}


@pytest.mark.parametrize("version", [None, 0, RESULTS_FORMAT_VERSION + 1])
def test_an_episode_record_of_another_version_is_run_again(tmp_path, version):
    path = tmp_path / "seed_1000000.json"
    record = {"checkpoint": CHECKPOINT, "result": RESULT}
    path.write_text(json.dumps(record if version is None else {"format_version": version, **record}))
    assert load_done(path, CHECKPOINT) is None
    path.write_text(json.dumps({"format_version": RESULTS_FORMAT_VERSION, **record}))
    assert load_done(path, CHECKPOINT).success is True
    assert load_done(path, {**CHECKPOINT, "step": 4}) is None, "another checkpoint's record is not reused either"


def test_a_results_file_of_another_version_is_refused_in_one_line(tmp_path):
    report = {"checkpoint": CHECKPOINT, "setting": "none", "tasks": {"ReopenDrawer-v1": {"success_rate": 1.0,
                                                                                       "episodes": 1}}}
    results = tmp_path / "eval" / "none" / "results.json"
    results.parent.mkdir(parents=True)
    results.write_text(json.dumps({"format_version": 0, **report}))
    with pytest.raises(InputError, match=r"results.json is of format_version 0; this code reads "
                                         rf"{RESULTS_FORMAT_VERSION}: evaluate again into a new out \(`python -m eval "):
        read_eval_reports(tmp_path / "eval")
    with pytest.raises(InputError, match="is of format_version 0"):
        read_evaluation(results)
    results.write_text(json.dumps({"format_version": RESULTS_FORMAT_VERSION, **report}))
    assert read_eval_reports(tmp_path / "eval")["none"]["tasks"]["ReopenDrawer-v1"]["success_rate"] == 1.0

    offline = tmp_path / "offline_sam2act" / "offline.json"
    offline.parent.mkdir()
    offline.write_text(json.dumps({"tasks": {}}))
    with pytest.raises(InputError, match=r"offline.json is of format_version None; this code reads "
                                         rf"{RESULTS_FORMAT_VERSION}: evaluate again into a new out \(`python -m "
                                         r"eval.offline "):
        read_evaluation(offline)


def test_a_memorybench_table_of_another_version_is_refused_in_one_line(tmp_path, capsys):
    from eval import memorybench
    from eval.memorybench_rows import TABLE_FORMAT_VERSION, read_table, table_document

    out = tmp_path / "results"
    out.mkdir()
    (out / "memorybench_cpu.json").write_text(json.dumps({"ReopenDrawer-v1": {"random": {"success": 0.3}}}))
    (tmp_path / "runs").mkdir()
    with pytest.raises(SystemExit) as info:
        memorybench.main([f"runs={tmp_path / 'runs'}", f"out={out}"])
    err = capsys.readouterr().err.strip().splitlines()
    assert info.value.code == 2 and len(err) == 1, err
    assert err[0].startswith("python -m eval.memorybench: error: ") and "memorybench_cpu.json is of format_version " \
        f"None; this code reads {TABLE_FORMAT_VERSION}: move it aside" in err[0], err
    (out / "memorybench_cpu.json").write_text(json.dumps(table_document({"ReopenDrawer-v1": {}})))
    assert read_table(out / "memorybench_cpu.json") == {"ReopenDrawer-v1": {}}
