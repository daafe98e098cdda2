"""eval.memorybench: the published table is assembled from a reproduce run's eval, offline and training records."""
from __future__ import annotations

import json

import pytest

from eval import memorybench, memorybench_factors, memorybench_rows
from eval.records import RESULTS_FORMAT_VERSION
from sam2act_ms.utils.cli import InputError


def _write(path, data) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))


def _closed_loop(task: str, successes: list[bool], decision: dict | None = None, weights: str = "0" * 64) -> dict:
    episodes = [{"task": task, "seed": 1_000_000 + i, "variation": i % 3, "success": s, "keyframes": 12,
                 "planning_failures": 0, "seconds": 1.0,
                 "subgoals": {"closed": True, "button_pressed": True, "reopened": s, "success": s}}
                for i, s in enumerate(successes)]
    per_variation = {str(v): sum(e["success"] for e in episodes if e["variation"] == v) / 2 for v in range(3)}
    return {"format_version": RESULTS_FORMAT_VERSION, "checkpoint": {"sha256": weights, "stage": "stage2"},
            "tasks": {task: {"episodes": len(episodes), "successes": sum(successes),
                             "success_rate": sum(successes) / len(successes), "per_variation": per_variation,
                             "closed_loop_decision": decision, "planning_failures": 0, "keyframes_mean": 12.0}},
            "episodes": {task: episodes}}


def _offline(task: str, accuracy: float) -> dict:
    return {"format_version": RESULTS_FORMAT_VERSION,
            "tasks": {task: {"episodes": 6, "overall": {"fine_cm": {"median": 0.8, "within_2cm": 0.9},
                                                        "gripper_acc": 0.97},
                             "memory_decision": {"accuracy": accuracy, "count": 6, "chance": 0.3333}}}}


def test_the_table_puts_both_policies_side_by_side(tmp_path, capsys):
    task = "ReopenDrawer-v1"
    runs = tmp_path / "runs"
    _write(runs / task / "eval_sam2act/none/results.json", _closed_loop(
        task, [True, False, False, True, False, False], {"right": 2, "wrong": 3, "never_reached": 1, "accuracy": 0.4}))
    _write(runs / task / "eval_sam2act_plus/none/results.json", _closed_loop(task, [True] * 6))
    _write(runs / task / "offline_sam2act/offline.json", _offline(task, 0.3333))
    _write(runs / task / "offline_sam2act_plus/offline.json", _offline(task, 1.0))
    _write(runs / task / "stage1/summary.json", {"steps": 3000, "seconds": 2700.0, "steps_per_second": 1.1})
    (runs / task / "stage1/config.yaml").write_text("augment:\n  enabled: true\n  yaw_range_deg: 0.0\n")
    (runs / task / "stage1/metrics.jsonl").write_text("\n".join(json.dumps(line) for line in [
        {"step": 10, "train/loss": 3.0},
        {"step": 500, f"eval/{task}/fine_cm_median": 3.4, f"eval/{task}/memory_decision": 0.33},
        {"step": 1000, f"eval/{task}/fine_cm_median": 0.8, f"eval/{task}/memory_decision": 0.33}]) + "\n")
    (runs / task / "phase_seconds").write_text("demos 300\nstage1 2710\nstage2 0\neval 93\n")  # scripts/lib/phases.sh
    (runs / "PutBlockBack-v1").mkdir()  # not run yet: left out

    assert memorybench.main([f"runs={runs}", f"out={tmp_path / 'results'}"]) == 0
    table = memorybench_rows.read_table(tmp_path / "results/memorybench_cpu.json")
    assert list(table) == [task]
    plain, plus = table[task]["sam2act"], table[task]["sam2act_plus"]
    assert plain["success"] == pytest.approx(2 / 6) and plus["success"] == 1.0 and plus["episodes"] == 6
    assert plain["memory_decision"] == 0.3333 and plus["memory_decision"] == 1.0
    assert plain["subgoals"] == {"closed": 1.0, "button_pressed": 1.0, "reopened": pytest.approx(2 / 6, abs=1e-4)}
    assert plain["training"]["steps"] == 3000 and plus["training"] is None
    assert plain["minutes"] == plus["minutes"] == {"demos": 5.0, "stage1": 45.2, "stage2": 0.0, "eval": 1.6}
    assert plain["training"]["augment"] == {"enabled": True, "yaw_range_deg": 0.0}  # from the run's config.yaml
    md = (tmp_path / "results/memorybench_cpu.md").read_text()
    assert "| ReopenDrawer-v1 | SAM2Act+ | **100** (6/6) (84) |" in md and "(48)" in md
    assert plain["closed_loop_decision"]["accuracy"] == 0.4 and plus["closed_loop_decision"] is None
    assert "| 40 (2 / 3 / 1) |" in md and "– (not recorded)" in md
    assert "SAM2Act+" in capsys.readouterr().out
    assert plain["training"]["curve"] == [[500, {"fine_cm_median": 3.4, "memory_decision": 0.33}],
                                          [1000, {"fine_cm_median": 0.8, "memory_decision": 0.33}]]
    assert (tmp_path / "results/memorybench_cpu_curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # a summary of a trainer that did not record its commit: "–"; without publish_weights: weights null
    assert plain["provenance"]["commit"] is None and plain["weights"] is None and plus["weights"] is None
    assert plain["provenance"]["test_seeds"] == "1000000-1000005" and md.splitlines()[2].endswith("| – (stale) |")


def test_rows_whose_runs_are_gone_are_kept_and_the_random_baseline_joins_the_table(tmp_path, capsys, monkeypatch):
    """runs/ may not survive until the next run: a rerun of one task replaces its rows and keeps the others' (a
    stale one marked so: make reproduce runs it again)."""
    stale = {}
    monkeypatch.setattr(memorybench_rows, "stale_reasons", lambda task, policy, row: stale.get((task, policy), []))
    out = tmp_path / "results/memorybench_cpu"
    first = tmp_path / "runs1"
    for task in ("ReopenDrawer-v1", "PutBlockBack-v1"):
        _write(first / task / "eval_sam2act/none/results.json", _closed_loop(task, [False] * 6))
        _write(first / task / "eval_sam2act_plus/none/results.json", _closed_loop(task, [True, False] * 3))
        _write(first / task / "stage1/summary.json", {"steps": 100, "seconds": 60.0, "steps_per_second": 1.7})
    assert memorybench.main([f"runs={first}", f"out={out.parent}"]) == 0
    older = memorybench_rows.read_table(out.with_suffix(".json"))  # as written before the curves were recorded
    for rows in older.values():
        del rows["sam2act"]["training"]["curve"]
    out.with_suffix(".json").write_text(json.dumps(memorybench_rows.table_document(older)))
    picture = out.with_name("memorybench_cpu_curves.png")
    picture.write_bytes(b"earlier picture")
    capsys.readouterr()

    second = tmp_path / "runs2"
    _write(second / "PutBlockBack-v1/eval_sam2act_plus/none/results.json", _closed_loop("PutBlockBack-v1", [True] * 6))
    _write(second / "PutBlockBack-v1/stage2/summary.json", {"steps": 100, "seconds": 60.0, "steps_per_second": 1.7})
    (second / "PutBlockBack-v1/stage2/metrics.jsonl").write_text(json.dumps(
        {"step": 50, "eval/PutBlockBack-v1/fine_cm_median": 2.0, "eval/PutBlockBack-v1/memory_decision": 1.0}) + "\n")
    random_results = {"format_version": RESULTS_FORMAT_VERSION, "tasks": {}, "episodes": {}}
    for task in ("ReopenDrawer-v1", "PutBlockBack-v1"):
        one = _closed_loop(task, [False] * 6)
        random_results["tasks"][task], random_results["episodes"][task] = one["tasks"][task], one["episodes"][task]
    _write(second / "random/none/results.json", random_results)
    assert memorybench.main([f"runs={second}", f"out={out.parent}"]) == 0
    table = memorybench_rows.read_table(out.with_suffix(".json"))
    assert table["PutBlockBack-v1"]["sam2act_plus"]["success"] == 1.0  # replaced by the new run
    assert table["PutBlockBack-v1"]["sam2act"]["success"] == 0.0  # kept
    assert table["ReopenDrawer-v1"]["sam2act_plus"]["success"] == 0.5  # kept
    assert table["ReopenDrawer-v1"]["random"]["success"] == 0.0 and table["ReopenDrawer-v1"]["random"]["episodes"] == 6
    printed = capsys.readouterr().out
    assert "kept from the earlier" in printed and "ReopenDrawer-v1 sam2act_plus" in printed
    assert "PutBlockBack-v1 sam2act_plus" not in printed.split("\n")[0]
    assert "| ReopenDrawer-v1 | random pose | **0** (0/6) (–) |" in out.with_suffix(".md").read_text()
    assert table["PutBlockBack-v1"]["sam2act_plus"]["training"]["curve"] == [
        [50, {"fine_cm_median": 2.0, "memory_decision": 1.0}]]
    assert picture.read_bytes() == b"earlier picture"  # the kept rows predate the curves: the picture stays
    assert "left as it is" in printed
    assert "no learning curves (rows from before they were recorded): PutBlockBack-v1, ReopenDrawer-v1" in printed

    # Once one task's rows all have curves, the picture shows that task; the others are named.
    _write(second / "PutBlockBack-v1/eval_sam2act/none/results.json", _closed_loop("PutBlockBack-v1", [False] * 6))
    _write(second / "PutBlockBack-v1/stage1/summary.json", {"steps": 100, "seconds": 60.0, "steps_per_second": 1.7})
    (second / "PutBlockBack-v1/stage1/metrics.jsonl").write_text(json.dumps(
        {"step": 50, "eval/PutBlockBack-v1/fine_cm_median": 3.0, "eval/PutBlockBack-v1/memory_decision": 0.25}) + "\n")
    assert memorybench.main([f"runs={second}", f"out={out.parent}"]) == 0
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "no learning curves (rows from before they were recorded): ReopenDrawer-v1" in capsys.readouterr().out

    stale[("ReopenDrawer-v1", "sam2act_plus")] = ["model: sam2act_ms/models/mvt.py changed since 0123456"]
    assert memorybench.main([f"runs={second}", f"out={out.parent}"]) == 0
    assert memorybench_rows.read_table(out.with_suffix(".json"))["ReopenDrawer-v1"]["sam2act_plus"]["success"] == 0.5
    row = [line for line in out.with_suffix(".md").read_text().splitlines() if "| ReopenDrawer-v1 | SAM2Act+ |" in line]
    assert row[0].endswith("| – (stale) |")
    assert ("stale (make reproduce runs it again): ReopenDrawer-v1 sam2act_plus: model: sam2act_ms/models/mvt.py "
            "changed since 0123456") in capsys.readouterr().out
    stale[("PutBlockBack-v1", "sam2act")] = ["executor: eval/rollout.py changed since 0123456"]  # a row in runs
    assert memorybench.main([f"runs={second}", f"out={out.parent}"]) == 0
    row = [line for line in out.with_suffix(".md").read_text().splitlines() if "| PutBlockBack-v1 | SAM2Act |" in line]
    assert row[0].endswith("| – (stale) |")
    assert "PutBlockBack-v1 sam2act: executor: eval/rollout.py changed" in capsys.readouterr().out


def test_make_reproduce_runs_what_is_missing_or_stale_and_moves_stale_runs_aside(tmp_path, monkeypatch, capsys):
    stale = {("PutBlockBack-v1", "sam2act_plus"): ["trainer: trainer/stage2.py changed since 0123456"],
             ("RearrangeBlock-v1", "sam2act"): ["demonstrators: its demos are of version ['v6'], today's is v7"]}
    monkeypatch.setattr(memorybench_rows, "stale_reasons", lambda task, policy, row: stale.get((task, policy), []))
    runs, out = tmp_path / "runs", tmp_path / "results/memorybench_cpu"
    for task in ("ReopenDrawer-v1", "PutBlockBack-v1"):  # finished runs: fresh, and one of them stale
        _write(runs / task / "eval_sam2act/none/results.json", _closed_loop(task, [False] * 6))
        _write(runs / task / "eval_sam2act_plus/none/results.json", _closed_loop(task, [True] * 6))
    previous = {"RearrangeBlock-v1": {"sam2act": {}, "sam2act_plus": {}}}  # only in the table, and stale
    previous.update({t: {"random": {}} for t in ("ReopenDrawer-v1", "PutBlockBack-v1", "RearrangeBlock-v1")})
    _write(out.with_suffix(".json"), memorybench_rows.table_document(previous))
    assert memorybench.main([f"runs={runs}", f"out={out.parent}", "plan=true"]) == 0
    assert capsys.readouterr().out.splitlines() == ["PutBlockBack-v1 rerun", "RearrangeBlock-v1 run"]
    (runs / "ReopenDrawer-v1/eval_sam2act_plus").rename(tmp_path / "gone")  # an unfinished run: it resumes
    del previous["ReopenDrawer-v1"]["random"]
    _write(out.with_suffix(".json"), memorybench_rows.table_document(previous))
    assert memorybench.main([f"runs={runs}", f"out={out.parent}", "plan=true"]) == 0
    assert capsys.readouterr().out.splitlines() == ["ReopenDrawer-v1 run", "PutBlockBack-v1 rerun",
                                                    "RearrangeBlock-v1 run", "random run"]


def test_missing_runs_are_one_clear_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        memorybench.main([f"runs={tmp_path / 'nothing'}", f"out={tmp_path / 'out'}"])
    assert exit_info.value.code == 2
    assert "is not a folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit):
        memorybench.main([f"runs={tmp_path / 'empty'}", f"out={tmp_path / 'out'}"])
    assert "holds no task with closed-loop results" in capsys.readouterr().err


CODE = {"commit": "0123456789abcdef0123456789abcdef01234567", "dirty": True}
MACHINE = {"platform": "Linux-x86_64", "cpus": 2, "python": "3.11.7", "torch": "2.14.1"}


def _trained_run(task_dir, policy: str, stage: str, step: int, saved_at: float) -> None:
    """A policy's closed loop, its stage's summary (with provenance) and the checkpoint the closed loop evaluated."""
    import torch

    results = _closed_loop(task_dir.name, [True, False] * 3)
    results["checkpoint"] = {"path": "elsewhere/last.pt", "stage": stage, "step": step, "saved_at": saved_at}
    _write(task_dir / f"eval_{policy}/none/results.json", results)
    _write(task_dir / f"{stage}/summary.json", {"steps": step, "seconds": 600.0, "steps_per_second": 1.0, "code": CODE,
                                                "machine": MACHINE, "demonstrator_versions": {task_dir.name: ["v7"]}})
    (task_dir / f"{stage}/checkpoints").mkdir(parents=True)
    torch.save({"format_version": 1, "stage": stage, "step": step, "saved_at": saved_at, "model": {"w": torch.arange(4.0)},
                "model_config": {}, "optimizer": {}, "config": {"run": {"steps": step}},
                "data": {"tasks": [task_dir.name]}, "code": CODE}, task_dir / f"{stage}/checkpoints/last.pt")


def test_rows_record_their_provenance_publish_their_weights_and_fill_the_readme(tmp_path, capsys):
    from sam2act_ms.models.published import check_published
    from sam2act_ms.utils.io import sha256_file

    task, runs, out = "ReopenDrawer-v1", tmp_path / "runs", tmp_path / "results/memorybench_cpu"
    _trained_run(runs / task, "sam2act", "stage1", 3000, 11.0)
    _trained_run(runs / task, "sam2act_plus", "stage2", 1000, 12.0)
    _write(out.with_suffix(".json"), memorybench_rows.table_document({"PutBlockBack-v1": {"sam2act": {
        # a row from before provenance was recorded
        "success": 0.2, "episodes": 30, "per_variation": {"0": 0.2}, "subgoals": {}, "memory_decision": None,
        "open_loop": None, "training": None}}}))
    readme = tmp_path / "README.md"
    before, after = "# Title\n\nText.\n<!-- memorybench-table:start -->\n", "<!-- memorybench-table:end -->\nMore.\n"
    readme.write_text(before + "| an old table |\n" + after)
    weights = tmp_path / "results/weights"
    assert memorybench.main([f"runs={runs}", f"out={out.parent}", f"publish_weights={weights}",
                             f"readme={readme}"]) == 0

    table = memorybench_rows.read_table(out.with_suffix(".json"))
    row = table[task]["sam2act_plus"]
    assert row["provenance"] == {"commit": CODE["commit"], "dirty": True, "demonstrator_versions": {task: ["v7"]},
                                 "machine": MACHINE, "evaluation_code": None, "test_seeds": "1000000-1000005",
                                 "wall_seconds": {"training": 600.0, "evaluation": 6.0}}
    path = weights / task / "sam2act_plus.safetensors"
    assert row["weights"] == {"path": str(path), "sha256": sha256_file(path)}
    assert check_published(path)["network"] == "SAM2Act+" and check_published(path)["step"] == 1000
    assert check_published(weights / task / "sam2act.safetensors")["network"] == "SAM2Act"
    md = out.with_suffix(".md").read_text()
    assert md.count("| 0123456 (dirty) (stale) |") == 2  # a dirty tree's code cannot be told
    assert [line for line in md.splitlines() if "PutBlockBack" in line][0].endswith("| – (stale) |")  # no commit
    assert readme.read_text() == before + md + after
    printed = capsys.readouterr().out
    assert "PutBlockBack-v1 sam2act: demonstrators: its demos are of version None, today's is " in printed
    assert "; model: the code that made it was not recorded; trainer: the code" in printed
    assert f"{task} sam2act_plus: demonstrators: its demos are of version ['v7'], today's is " in printed
    assert "model: made from a work tree that differed from commit 0123456" in printed

    readme.write_text("no markers\n")
    out.with_suffix(".json").unlink()
    with pytest.raises(SystemExit) as exit_info:
        memorybench.main([f"runs={runs}", f"out={out.parent}", f"readme={readme}"])
    assert exit_info.value.code == 2 and "<!-- memorybench-table:start -->" in capsys.readouterr().err
    assert not out.with_suffix(".json").exists()  # checked before anything is written

    results = runs / task / "eval_sam2act/none/results.json"  # the closed loop of another checkpoint
    evaluated = json.loads(results.read_text())
    evaluated["checkpoint"]["step"] = 2500
    results.write_text(json.dumps(evaluated))
    with pytest.raises(SystemExit):
        memorybench.main([f"runs={runs}", f"out={out.parent}", f"publish_weights={weights}"])
    assert "stage1/checkpoints/last.pt (step 3000) is not the checkpoint" in capsys.readouterr().err


def test_changed_code_counts_code_not_comments_docstrings_or_layout(tmp_path, monkeypatch):
    import subprocess

    from sam2act_ms.utils import provenance

    def git(*args):
        return subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True, text=True).stdout

    git("init", "-q")
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg/a.py").write_text('"""Module."""\n\ndef f(x):\n    """Doc."""\n    return x + 1  # one\n')
    (tmp_path / "pkg/b.yaml").write_text("size: 8\n")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "first")
    commit = git("rev-parse", "HEAD").strip()
    monkeypatch.setattr(provenance, "REPO_ROOT", tmp_path)
    assert provenance.changed_code(commit, ("pkg",)) == []
    (tmp_path / "pkg/a.py").write_text('"""Other words."""\ndef f(x):\n    return (x +\n            1)  # two\n')
    assert provenance.changed_code(commit, ("pkg",)) == []  # the same code
    (tmp_path / "pkg/a.py").write_text("def f(x):\n    return x + 2\n")
    (tmp_path / "pkg/c.py").write_text("y = 1\n")  # new, untracked
    assert provenance.changed_code(commit, ("pkg",)) == ["pkg/a.py", "pkg/c.py"]
    assert provenance.changed_code(commit, ("pkg", ":(exclude)pkg/c.py")) == ["pkg/a.py"]  # as CODE_PARTS excludes
    (tmp_path / "pkg/b.yaml").write_text("size: 16\n")
    assert provenance.changed_code(commit, ("pkg/b.yaml",)) == ["pkg/b.yaml"]
    assert provenance.changed_code("f" * 40, ("pkg",)) is None  # not in this history


def test_a_row_is_stale_when_its_demos_or_code_differ_from_todays(monkeypatch):
    from tasks.generation.version import demonstrator_version

    task, today = "ReopenDrawer-v1", demonstrator_version("ReopenDrawer-v1")
    changes = {}
    monkeypatch.setattr("sam2act_ms.utils.provenance.changed_code", lambda commit, paths: changes.get(paths[0], []))
    code = {"commit": "0123456789abcdef0123456789abcdef01234567", "dirty": False}
    row = {"provenance": {**code, "demonstrator_versions": {task: [today]}, "evaluation_code": code}}
    assert memorybench_rows.stale_reasons(task, "sam2act_plus", row) == []
    changes["trainer"] = ["trainer/stage2.py"]
    assert memorybench_rows.stale_reasons(task, "sam2act_plus", row) == [
        "trainer: trainer/stage2.py changed since 0123456"]
    assert memorybench_rows.stale_reasons(task, "random", row) == []  # the baseline has no trainer
    changes["eval/__main__.py"] = None  # the commit is not in this clone
    assert "executor: commit 0123456 is not in this clone's history" in memorybench_rows.stale_reasons(
        task, "random", row)
    row["provenance"]["demonstrator_versions"] = {task: ["0000000000000000"]}
    assert memorybench_rows.stale_reasons(task, "sam2act", row)[0] == (
        f"demonstrators: its demos are of version ['0000000000000000'], today's is {today}")


def test_the_factor_block_holds_each_policy_under_each_factor_and_keeps_what_a_later_run_lacks(tmp_path, capsys):
    task, published = "ReopenDrawer-v1", "a" * 64
    out = tmp_path / "results"
    row = memorybench_rows.closed_loop_row(_closed_loop(task, [True] * 6), task)
    row["weights"] = {"path": "w.safetensors", "sha256": published}
    _write(out / "memorybench_cpu.json", memorybench_rows.table_document({task: {"sam2act_plus": row}}))
    factors = tmp_path / "factors"
    decision = {"right": 4, "wrong": 2, "never_reached": 0, "accuracy": 0.6667}
    _write(factors / task / "sam2act_plus/light_color/results.json",
           _closed_loop(task, [True, True, False, True, False, True], decision, published))
    _write(factors / task / "sam2act/mo_color/results.json",
           _closed_loop(task, [False] * 6, weights="b" * 64))  # not the weights the table publishes (it has none)

    assert memorybench.main(["runs=null", f"factors={factors}", f"out={out}"]) == 0
    assert "stale factor entry (its weights are not the row's): ReopenDrawer-v1 sam2act mo_color" in \
        capsys.readouterr().out
    block = memorybench_rows.read_document(out / "memorybench_cpu.json")["factors"][task]
    light = block["sam2act_plus"]["light_color"]
    assert light["success"] == pytest.approx(4 / 6) and light["episodes"] == 6
    assert light["closed_loop_decision"] == decision and light["weights_sha256"] == published
    assert light["subgoals"]["reopened"] == pytest.approx(4 / 6, abs=1e-4)
    assert block["sam2act"]["mo_color"]["success"] == 0.0
    md = (out / "memorybench_cpu_factors.md").read_text()
    assert "| setting | ReopenDrawer-v1 SAM2Act | ReopenDrawer-v1 SAM2Act+ |" in md
    assert "| none (the table's row) | – | 100 |" in md  # the table's SAM2Act+ row; it has no SAM2Act row
    assert "| mo_color | 0 (stale) | – |" in md and "| light_color | – | 67 (4/2/0) |" in md
    assert "| **mean over the factors** | 0 (1 factors) | 67 (1 factors) |" in md
    assert (out / "memorybench_cpu_factors.png").read_bytes()[:4] == b"\x89PNG"
    # what make memorybench-factors still runs: the missing, the stale, and those with too few episodes
    todo = memorybench_factors.evaluations_to_run(out / "memorybench_cpu.json", 6, [task], ["sam2act_plus", "sam2act"],
                                                  ["light_color", "mo_color"])
    assert todo == [f"{task} sam2act_plus mo_color", f"{task} sam2act light_color", f"{task} sam2act mo_color"]
    assert f"{task} sam2act_plus light_color" in memorybench_factors.evaluations_to_run(
        out / "memorybench_cpu.json", 7, [task], ["sam2act_plus"], ["light_color"])
    with pytest.raises(InputError, match=r"settings: \['none'\] are not among mo_color"):
        memorybench_factors.evaluations_to_run(out / "memorybench_cpu.json", 6, [task], ["sam2act"], ["none"])

    # a later run with one new factor keeps the earlier entries; one without factors keeps the block
    _write(factors / task / "sam2act_plus/mo_color/results.json", _closed_loop(task, [False] * 6, decision, published))
    (factors / task / "sam2act_plus/light_color/results.json").unlink()
    assert memorybench.main(["runs=null", f"factors={factors}", f"out={out}"]) == 0
    assert "ReopenDrawer-v1 sam2act_plus light_color" in capsys.readouterr().out  # named as kept
    assert memorybench.main(["runs=null", f"out={out}"]) == 0
    block = memorybench_rows.read_document(out / "memorybench_cpu.json")["factors"][task]
    assert set(block["sam2act_plus"]) == {"mo_color", "light_color"}
    assert block["sam2act_plus"]["light_color"]["success"] == pytest.approx(4 / 6)


def test_a_factor_folder_that_is_not_a_factor_is_refused_by_name(tmp_path, capsys):
    task = "ReopenDrawer-v1"
    out = tmp_path / "results"
    _write(out / "memorybench_cpu.json", memorybench_rows.table_document({task: {}}))
    _write(tmp_path / "factors" / task / "sam2act/none/results.json", _closed_loop(task, [True] * 6))
    with pytest.raises(SystemExit):
        memorybench.main(["runs=null", f"factors={tmp_path / 'factors'}", f"out={out}"])
    err = capsys.readouterr().err
    assert "sam2act/none is not a factor's evaluation" in err and "mo_color" in err


def test_phase_seconds_add_up_over_the_runs_of_a_resumed_script(tmp_path):
    """scripts/lib/phases.sh, as reproduce_task.sh and colosseum.sh use it: a rerun adds to the file, and what
    ``phase_minutes`` reads back is what the rows record."""
    import subprocess
    from pathlib import Path

    file = tmp_path / "phase_seconds"
    script = (f"source {Path(__file__).parents[1] / 'scripts/lib/phases.sh'}; phases_init {file} demos eval; "
              "phase_start demos; PHASE_T0=$((PHASE_T0 - 90)); phase_end demos; phase_minutes demos")
    for expected in ("1.5", "3.0"):
        out = subprocess.run(["bash", "-euo", "pipefail", "-c", script], capture_output=True, text=True, check=True)
        assert out.stdout == expected
    assert file.read_text() == "demos 180\neval 0\n"
    assert memorybench_rows.phase_minutes(file) == {"demos": 3.0, "eval": 0.0}
    # a run that fails (or is stopped) inside a phase keeps the seconds it ran
    failing = (f"source {Path(__file__).parents[1] / 'scripts/lib/phases.sh'}; phases_init {file} demos eval; "
               "phase_start eval; PHASE_T0=$((PHASE_T0 - 60)); false; echo unreachable")
    out = subprocess.run(["bash", "-euo", "pipefail", "-c", failing], capture_output=True, text=True)
    assert out.returncode == 1 and "unreachable" not in out.stdout, "the failure's status is the script's"
    assert file.read_text() == "demos 180\neval 60\n"
    mismatched = (f"source {Path(__file__).parents[1] / 'scripts/lib/phases.sh'}; phases_init {file} demos eval; "
                  "phase_start eval; phase_end demos")
    out = subprocess.run(["bash", "-euo", "pipefail", "-c", mismatched], capture_output=True, text=True)
    assert out.returncode == 2 and "phase_end demos, but the phase running is 'eval'" in out.stderr
