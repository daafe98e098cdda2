"""Every command line answers bad input with one line on stderr (``python -m <cli>: error: ...``, naming the value
and what is allowed) and exit status 2, never a traceback; and its ``--help`` names it, shows the defaults and
prints its description once. The commands run in-process (``main(argv)``); nothing heavy is built before the
error."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from sam2act_ms.utils.cli import command_name

REPO = Path(__file__).resolve().parents[1]
STAGE1_YAML = str(REPO / "configs/train/stage1_cpu.yaml")
STAGE2_YAML = str(REPO / "configs/train/stage2_cpu.yaml")


def fails(main, argv: list[str], capsys, prog: str, *needles: str, one_line: bool = True) -> str:
    """Run ``main(argv)``: it must exit with status 2 and end stderr with ``python -m <prog>: error: ...`` holding
    every needle (argparse's own errors print the usage above that line: ``one_line=False``)."""
    with pytest.raises(SystemExit) as info:
        main(argv)
    err = capsys.readouterr().err
    assert info.value.code == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert lines[-1].startswith(f"{command_name(prog)}: error: "), err
    for needle in needles:
        assert needle in lines[-1], lines[-1]
    if one_line:
        assert len(lines) == 1, err
    return lines[-1]


@pytest.fixture
def fake_demos(tmp_path):
    """A demos root whose every MemoryBench task has one (unreadable) commit record: enough for the checks that
    run before any episode is read."""
    root = tmp_path / "demos"
    for task in ("ReopenDrawer-v1", "PutBlockBack-v1", "RearrangeBlock-v1"):
        (root / task / "episodes").mkdir(parents=True)
        (root / task / "episodes/seed_0000000.json").write_text("{}")
    return root


@pytest.fixture
def junk(tmp_path):
    path = tmp_path / "random.pt"
    path.write_bytes(bytes(range(256)) * 8)
    return path


# ------------------------------------------------------------------------------------------------ trainer
def test_trainer_stage1_bad_input(tmp_path, fake_demos, capsys):
    from trainer.stage1 import main

    empty = tmp_path / "empty"
    empty.mkdir()
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    base = ["--config", STAGE1_YAML, f"run.dir={tmp_path / 'run'}", f"data.replay={tmp_path / 'replay'}"]
    on_demos = [*base, f"data.demos={fake_demos}"]
    prog = "trainer.stage1"
    fails(main, ["--config", str(tmp_path / "missing.yaml")], capsys, prog, "config file not found", "missing.yaml")
    fails(main, [*on_demos, "foo.bar=1"], capsys, prog, "unknown config key(s) ['foo']", "allowed:", "'batch_size'")
    fails(main, [*on_demos, "batch_size=-1"], capsys, prog, "batch_size must be >= 1, got -1")
    fails(main, [*on_demos, "batch_size=abc"], capsys, prog, "batch_size='abc'", "expected an integer")
    fails(main, [*on_demos, "run.steps=[1, 2]"], capsys, prog, "run.steps=[1, 2]", "expected an integer")
    fails(main, [*on_demos, "batch_size"], capsys, prog, "'batch_size' must look like key.sub=value")
    fails(main, [*on_demos, "run.device=tpu"], capsys, prog, "run.device must be auto, cpu or cuda, got 'tpu'")
    fails(main, [*on_demos, "model_overrides=[upsampler.mode=triple]"], capsys, prog, "upsampler.mode='triple'",
          "allowed")
    fails(main, [*base, f"data.demos={empty}"], capsys, prog, "holds no episodes of ReopenDrawer-v1",
          "python -m tasks.generate tasks=ReopenDrawer-v1")
    line = fails(main, [*on_demos, "data.tasks=[NoSuch-v1]"], capsys, prog, "unknown task 'NoSuch-v1'",
                 "ReopenDrawer-v1", "PutBlockBack-v1")
    assert "episodes" not in line, "an unknown task is not reported as missing demos"
    fails(main, [*on_demos, f"run.dir={a_file}/run"], capsys, prog, "run.dir=", "a file")
    assert not (tmp_path / "run").exists() and not (tmp_path / "replay").exists(), "nothing built before the error"


def test_trainer_stage2_bad_input(tmp_path, fake_demos, junk, capsys):
    from trainer.stage2 import main

    base = ["--config", STAGE2_YAML, f"data.demos={fake_demos}", f"run.dir={tmp_path / 'run'}",
            f"data.replay={tmp_path / 'replay'}"]
    prog = "trainer.stage2"
    fails(main, ["--config", str(tmp_path / "missing.yaml")], capsys, prog, "config file not found")
    fails(main, [*base, f"init={tmp_path / 'missing.pt'}"], capsys, prog, "checkpoint not found", "missing.pt")
    fails(main, [*base, f"init={junk}"], capsys, prog, "is not a complete checkpoint archive")
    fails(main, [*base, "windows=0"], capsys, prog, "windows must be >= 1, got 0")
    fails(main, [*base, "window=abc"], capsys, prog, "window='abc'", "expected an integer")


def test_trainer_cli_exit_status_in_a_process(tmp_path):
    """The module's own entry point (``sys.exit(main())``) as a shell runs it."""
    done = subprocess.run([sys.executable, "-m", "trainer.stage1", "--config", str(tmp_path / "none.yaml")],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [f"python -m trainer.stage1: error: config file not found: "
                                                f"{tmp_path / 'none.yaml'}"]


# ------------------------------------------------------------------------------------------------ eval
def test_eval_bad_input(tmp_path, junk, capsys):
    from eval.__main__ import main

    out = [f"out={tmp_path / 'eval'}"]
    prog = "eval"
    fails(main, [f"checkpoint={tmp_path / 'missing.pt'}", *out], capsys, prog, "checkpoint=", "no such file")
    fails(main, [f"checkpoint={junk}", *out], capsys, prog, "random.pt is not a complete checkpoint archive")
    fails(main, [f"checkpoint={junk}", "perturbation=bogus", *out], capsys, prog,
          "unknown perturbation factor(s) ['bogus']", "light_color")
    fails(main, [f"checkpoint={junk}", "episodes=0", *out], capsys, prog, "episodes must be >= 1, got 0")
    fails(main, [f"checkpoint={junk}", "max_keyframes=0", *out], capsys, prog, "max_keyframes must be >= 1, got 0")
    fails(main, [f"checkpoint={junk}", "seed_start=-1", *out], capsys, prog, "seed_start must be >= 0, got -1")
    fails(main, [f"checkpoint={junk}", "workers=two", *out], capsys, prog, "workers='two'", "expected an integer")
    fails(main, [f"checkpoint={junk}", "device=tpu", *out], capsys, prog, "device='tpu' is not one of")
    fails(main, [f"checkpoint={junk}", "video_cameras=side", *out], capsys, prog, "video_cameras='side'", "'all'")
    fails(main, [f"checkpoint={junk}", "shard=2/2", *out], capsys, prog, "shard='2/2': expected K/N")
    fails(main, ["checkpoint=random", *out], capsys, prog, "checkpoint=random (the random-pose baseline) needs tasks")
    # checked before the checkpoint loads: a task error even though the checkpoint is junk
    fails(main, [f"checkpoint={junk}", "tasks=NoSuch-v1", *out], capsys, prog,
          "tasks: task 'NoSuch-v1' is unknown", "ReopenDrawer-v1")
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    fails(main, [f"checkpoint={junk}", f"out={a_file}"], capsys, prog, "out=", "is a file")
    assert not (tmp_path / "eval").exists()


def test_colosseum_bad_input(tmp_path, capsys):
    from eval.colosseum import main

    prog = "eval.colosseum"
    fails(main, [f"results={tmp_path / 'missing.json'}"], capsys, prog, "missing.json: no such file")
    not_json = tmp_path / "results.json"
    not_json.write_text("{task: ")
    fails(main, [f"results={not_json}"], capsys, prog, "is not valid JSON")
    not_json.write_bytes(bytes(range(128, 256)))
    fails(main, [f"results={not_json}"], capsys, prog, "is not a JSON file")
    not_json.write_text("[0.5]")
    fails(main, [f"results={not_json}"], capsys, prog, "must hold a non-empty JSON object")
    not_json.write_text('{"A": {"none": "high"}}')
    fails(main, [f"results={not_json}"], capsys, prog, "success rate 'high' is not a number")
    fails(main, [f"results={tmp_path}"], capsys, prog, "no <setting>/results.json under")
    fails(main, [], capsys, prog, "give one of results=..., plan=true or reusable=...; got none")
    fails(main, [f"results={tmp_path}", "plan=true"], capsys, prog, "got results, plan")
    fails(main, [f"results={tmp_path}", f"out={tmp_path / 'result.txt'}"], capsys, prog, "the result is a .json file")
    fails(main, [f"results={not_json}", f"out={tmp_path / 'result.json'}"], capsys, prog,
          "out needs results to be an eval out folder")
    fails(main, [f"results={tmp_path}", "random=runs/random"], capsys, prog, "random, minutes, weights and readme go with out")
    fails(main, [f"results={tmp_path}", "readme=README.md"], capsys, prog, "random, minutes, weights and readme go with out")
    fails(main, [f"results={tmp_path}", f"out={tmp_path / 'r.json'}", f"readme={tmp_path / 'NO.md'}"], capsys, prog,
          "NO.md")
    fails(main, [f"results={tmp_path}", f"out={tmp_path / 'r.json'}", "minutes.demos=1"], capsys, prog,
          "minutes lacks train, eval")
    fails(main, [f"results={tmp_path}", f"out={tmp_path / 'r.json'}", "minutes.demos=1", "minutes.train=2",
                 "minutes.eval=x"], capsys, prog, "minutes.eval='x'", "expected a number")
    fails(main, [f"results={tmp_path}", f"out={tmp_path / 'r.json'}", "minutes.gpu=1"], capsys, prog, "'gpu'",
          "allowed: ['demos', 'eval', 'train']")
    fails(main, [f"results={tmp_path}", f"out={tmp_path / 'r.json'}", "minutes.demos=-1", "minutes.train=2",
                 "minutes.eval=3"], capsys, prog, "minutes.demos must be >= 0, got -1.0")
    fails(main, ["plan=true"], capsys, prog, "plan needs tasks=...")
    fails(main, ["plan=true", "tasks=PutBlockBack-v1"], capsys, prog,
          "tasks: 'PutBlockBack-v1' is not a task of The Colosseum suite")
    fails(main, ["plan=true", "tasks=OpenDrawer-v1", "settings=fog"], capsys, prog,
          "settings: unknown setting(s) ['fog']")
    fails(main, ["reusable=w.safetensors", "tasks=OpenDrawer-v1", "steps=10"], capsys, prog,
          "reusable needs train_episodes=...")
    fails(main, ["reusable=w.safetensors", "tasks=OpenDrawer-v1", "steps=10", "train_episodes=5"], capsys, prog,
          "reusable needs augment_yaw_deg=...")
    fails(main, ["reusable=w.safetensors", "tasks=OpenDrawer-v1", "steps=0", "train_episodes=5",
                 "augment_yaw_deg=0"], capsys, prog, "steps must be >= 1, got 0")
    fails(main, ["reusable=w.safetensors", "tasks=OpenDrawer-v1", "steps=10", "train_episodes=5",
                 "augment_yaw_deg=-45"], capsys, prog, "augment_yaw_deg must be >= 0, got -45")
    fails(main, ["plan=true", "tasks=OpenDrawer-v1", "steps=10"], capsys, prog,
          "steps, train_episodes and augment_yaw_deg go with")


def test_offline_memorybench_and_publish_bad_values(tmp_path, junk, capsys):
    from eval.memorybench import main as memorybench
    from eval.offline import main as offline
    from eval.publish import main as publish

    a_file = tmp_path / "a_file"
    a_file.write_text("")
    demos = f"demos={tmp_path / 'demos'}"
    fails(offline, [demos], capsys, "eval.offline", "checkpoint is required (give checkpoint=...)")
    fails(offline, [f"checkpoint={junk}", demos, "episodes=0"], capsys, "eval.offline", "episodes must be >= 1, got 0")
    fails(offline, [f"checkpoint={tmp_path / 'nope.pt'}", demos], capsys, "eval.offline", "nope.pt", "no such file")
    fails(offline, [f"checkpoint={junk}", demos, f"out={a_file}"], capsys, "eval.offline", "out=", "is a file")
    fails(offline, [f"checkpoint={junk}", demos, "device=gpu"], capsys, "eval.offline", "device='gpu' is not one of")
    fails(offline, [f"checkpoint={junk}", demos], capsys, "eval.offline", "holds no <task>/episodes/",
          "python -m tasks.generate tasks=<id> seed_start=1000000")
    fails(memorybench, [f"runs={tmp_path / 'nothing'}", f"out={tmp_path / 'out'}"], capsys, "eval.memorybench",
          "is not a folder")
    fails(memorybench, [f"out={a_file}"], capsys, "eval.memorybench", "out=", "is a file")
    fails(memorybench, [f"out={tmp_path}", f"readme={tmp_path / 'no_readme.md'}"], capsys, "eval.memorybench",
          "readme=", "no such file")
    fails(memorybench, [f"out={tmp_path}", "plan=yes please"], capsys, "eval.memorybench", "plan=", "true or false")
    fails(publish, [f"checkpoint={junk}"], capsys, "eval.publish", "out is required (give out=...)")
    fails(publish, [f"checkpoint={tmp_path / 'nope.pt'}", f"out={tmp_path / 'w.safetensors'}"], capsys,
          "eval.publish", "checkpoint=", "no such file")
    fails(publish, [f"checkpoint={junk}", f"out={tmp_path / 'w.pt'}"], capsys, "eval.publish",
          "published weights are written as *.safetensors")
    fails(publish, [f"checkpoint={junk}", f"out={tmp_path}"], capsys, "eval.publish", "is a folder; name a file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "random.pt"]


# ------------------------------------------------------------------------------------------------ tasks
def test_tasks_clis_bad_output_paths(tmp_path, capsys):
    from tasks.perturbation_gallery import main as gallery
    from tasks.generate import main as generate
    from tasks.demo_gallery import main as task_gallery
    from tasks.colosseum.gallery import main as suite_gallery

    a_file = tmp_path / "a_file"
    a_file.write_text("")
    prog = "tasks.perturbation_gallery"
    fails(gallery, ["tasks=PutBlockBack-v1", f"out={a_file / 'sheet.png'}"], capsys, prog, "sheet.png",
          "a file, not a folder")
    fails(gallery, ["tasks=PutBlockBack-v1", f"out={tmp_path}"], capsys, prog, "is a folder")
    fails(gallery, ["tasks=PutBlockBack-v1", "out=x.png", "size=0"], capsys, prog, "size must be >= 1, got 0")
    fails(gallery, ["tasks=PutBlockBack-v1", "out=x.png", "seeds=[0, -1]"], capsys, prog, "seeds must be >= 0, got -1")
    fails(gallery, ["tasks=[PutBlockBack-v1, ReopenDrawer-v1]", "out=x.png"], capsys, prog, "give exactly one task")
    fails(gallery, ["tasks=CloseBox-v1", "out=x.png"], capsys, prog, "tasks='CloseBox-v1' is not one of",
          "PutBlockBack-v1")
    fails(gallery, ["out=x.png"], capsys, prog, "tasks is required")
    fails(task_gallery, [f"out={a_file}"], capsys, "tasks.demo_gallery", "out=", "is a file")
    fails(task_gallery, [f"out={a_file / 'docs'}"], capsys, "tasks.demo_gallery", "a file")
    fails(task_gallery, ["seed=-1"], capsys, "tasks.demo_gallery", "seed must be >= 0, got -1")
    fails(suite_gallery, ["size=32"], capsys, "tasks.colosseum.gallery", "size must be >= 64, got 32")
    fails(suite_gallery, ["tasks=ReopenDrawer-v1"], capsys, "tasks.colosseum.gallery",
          "tasks='ReopenDrawer-v1' is not one of", "CloseBox-v1")
    fails(suite_gallery, [f"out={tmp_path}"], capsys, "tasks.colosseum.gallery", "is a folder")
    fails(generate, ["tasks=ReopenDrawer-v1", "episodes=1", f"out={a_file}"], capsys, "tasks.generate",
          "out=", "is a file")
    fails(generate, ["tasks=ReopenDrawer-v1", f"out={tmp_path}", "episodes=0"], capsys,
          "tasks.generate", "episodes must be >= 1, got 0")
    fails(generate, ["tasks=[ReopenDrawer-v1, NoSuch-v1]", f"out={tmp_path}"], capsys, "tasks.generate",
          "task 'NoSuch-v1' is unknown", "ReopenDrawer-v1")
    fails(generate, ["tasks=ReopenDrawer-v1", f"out={tmp_path}", "variation=7"], capsys, "tasks.generate",
          "variation 7 out of range for ReopenDrawer-v1: allowed 0..2")
    fails(generate, [f"out={tmp_path}"], capsys, "tasks.generate", "tasks is required (give tasks=...)")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_tasks_demonstrator_checks_bad_input(tmp_path, capsys):
    from tasks.colosseum.measure import main as measure
    from tasks.perturbations.report import main as report

    fails(measure, ["episodes=0"], capsys, "tasks.colosseum.measure", "episodes must be >= 1, got 0")
    fails(measure, ["tasks=ReopenDrawer-v1"], capsys, "tasks.colosseum.measure",
          "tasks='ReopenDrawer-v1' is not one of", "CloseBox-v1")
    fails(measure, ["workers=0"], capsys, "tasks.colosseum.measure", "workers must be >= 1, got 0")
    fails(measure, [f"out={tmp_path}"], capsys, "tasks.colosseum.measure", "is a folder")
    fails(report, ["settings=[none, bogus]"], capsys, "tasks.perturbations.report", "settings='bogus' is not one of",
          "light_color")
    fails(report, ["episodes=0"], capsys, "tasks.perturbations.report", "episodes must be >= 1, got 0")
    fails(report, ["tasks=NoSuch-v1"], capsys, "tasks.perturbations.report", "tasks='NoSuch-v1' is not one of")
    assert list(tmp_path.iterdir()) == []


def test_tasks_replay_bad_input(tmp_path, capsys):
    from tasks.replay import main

    traj = f"traj_path={tmp_path / 'seed_0000000.h5'}"
    fails(main, [traj], capsys, "tasks.replay", "traj_path=", "no such file")
    (tmp_path / "seed_0000000.h5").write_bytes(b"")
    fails(main, [traj], capsys, "tasks.replay", "seed_0000000.json", "no such file")
    (tmp_path / "seed_0000000.json").write_text("[]")
    fails(main, [traj], capsys, "tasks.replay", "is not a ManiSkill trajectory record")
    fails(main, [traj, "render_mode=video"], capsys, "tasks.replay", "render_mode='video' is not one of")
    fails(main, [], capsys, "tasks.replay", "traj_path is required")


def test_tasks_export_lerobot_bad_input(tmp_path, capsys):
    from tasks.export_lerobot import main

    prog = "tasks.export_lerobot"
    out = f"out={tmp_path / 'lerobot'}"
    fails(main, [f"demos={tmp_path / 'missing'}", out], capsys, prog, "demos=", "no such folder")
    fails(main, [f"demos={tmp_path}", out, "stride=0"], capsys, prog, "stride must be >= 1, got 0")
    fails(main, [f"demos={tmp_path}", out, "tasks=ReopenDrawer-v1"], capsys, prog,
          "tasks: no ['ReopenDrawer-v1'] demos under demos=")
    fails(main, [f"demos={tmp_path}"], capsys, prog, "out is required")
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------------------------------ benchmarks, pictures
def script_main(path: str):
    """The ``main`` of a script run by path (``scripts/`` is not a package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(Path(path).stem, REPO / path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module.main


def test_benchmarks_bad_input(tmp_path, junk, capsys):
    from benchmarks import env_steps, eval_workers, memory, models, renderer, variation_signature

    fails(env_steps.main, ["steps=0"], capsys, "benchmarks.env_steps", "steps must be >= 1, got 0")
    fails(env_steps.main, ["image_size=0"], capsys, "benchmarks.env_steps", "image_size must be >= 1, got 0")
    fails(env_steps.main, ["tasks=[NoSuch-v1]"], capsys, "benchmarks.env_steps", "task 'NoSuch-v1' is unknown",
          "ReopenDrawer-v1")
    fails(memory.main, ["scales=[cpu,huge]"], capsys, "benchmarks.memory", "scales='huge' is not one of ['cpu', 'paper']")
    fails(memory.main, ["device=tpu"], capsys, "benchmarks.memory", "device='tpu' is not one of")
    fails(memory.main, [f"out={tmp_path}"], capsys, "benchmarks.memory", "out=", "is a folder")
    fails(models.main, [f"models=[{tmp_path / 'missing.yaml'}]"], capsys, "benchmarks.models", "missing.yaml",
          "no such file")
    fails(models.main, ["train_batch=0"], capsys, "benchmarks.models", "train_batch must be >= 1, got 0")
    fails(models.main, ["devices=[cpu,tpu]"], capsys, "benchmarks.models", "devices='tpu' is not one of")
    fails(renderer.main, ["sizes=[224,0]"], capsys, "benchmarks.renderer", "sizes must be >= 1, got 0")
    fails(renderer.main, ["splat_radius=-1"], capsys, "benchmarks.renderer", "splat_radius must be >= 0, got -1")
    fails(renderer.main, ["repeats=abc"], capsys, "benchmarks.renderer", "repeats='abc'", "expected an integer")
    prog = "benchmarks.variation_signature"
    fails(variation_signature.main, ["episodes=1"], capsys, prog, "episodes must be >= 2, got 1")
    fails(variation_signature.main, ["tasks=PickCube-v1"], capsys, prog, "tasks='PickCube-v1' is not one of",
          "ReopenDrawer-v1")
    fails(variation_signature.main, [f"checkpoint={tmp_path / 'missing.pt'}"], capsys, prog, "missing.pt",
          "no such file")
    fails(variation_signature.main, [f"checkpoint={junk}"], capsys, prog, "is not a complete checkpoint archive")
    prog = "benchmarks.eval_workers"
    fails(eval_workers.main, ["workers=[1,0]"], capsys, prog, "workers must be >= 1, got 0")
    fails(eval_workers.main, ["workers=[]"], capsys, prog, "workers is empty")
    fails(eval_workers.main, [f"checkpoint={tmp_path / 'missing.pt'}"], capsys, prog, "missing.pt", "no such file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["random.pt"]


def test_trainer_bench_bad_input(tmp_path, capsys):
    from trainer.bench import main

    model = f"model={REPO / 'configs/model/sam2act_cpu.yaml'}"
    fails(main, [model, f"replay={tmp_path / 'none'}"], capsys, "trainer.bench", "replay=", "no such folder")
    fails(main, [model, f"replay={tmp_path}"], capsys, "trainer.bench", "is not a built replay (no replay.json)")
    fails(main, [model, f"replay={tmp_path}", "threads=[1,0]"], capsys, "trainer.bench", "threads must be >= 1, got 0")
    fails(main, [f"model={tmp_path / 'missing.yaml'}"], capsys, "trainer.bench", "missing.yaml", "no such file")
    fails(main, [model, f"replay={tmp_path}", "batch_size=0"], capsys, "trainer.bench",
          "batch_size must be >= 1, got 0")
    fails(main, [model, f"replay={tmp_path}", "variants=[eager,fp8]"], capsys, "trainer.bench",
          "variants: unknown ['fp8']; allowed: ['eager', 'bf16', 'math', 'compile']")


def test_picture_scripts_bad_input(tmp_path, capsys):
    pictures, views = (script_main(f"scripts/{name}.py") for name in ("make_training_pictures", "make_virtual_views"))

    prog = "scripts/make_training_pictures.py"
    fails(pictures, [f"run={tmp_path}"], capsys, prog, "holds no stage1/checkpoints/last.pt")
    prog = "scripts/make_virtual_views.py"
    fails(views, ["size=0"], capsys, prog, "size must be >= 1, got 0")
    fails(views, ["seed=-1"], capsys, prog, "seed must be >= 0, got -1")
    fails(views, [f"out={tmp_path}"], capsys, prog, "out=", "is a folder")
    prog = "scripts/colosseum_instruction_choices.py"
    fails(script_main(prog), [f"eval_dir={tmp_path}"], capsys, prog, "has no folder of SlideBlockToColorTarget-v1")
    assert list(tmp_path.iterdir()) == []
