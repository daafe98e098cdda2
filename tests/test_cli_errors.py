"""Every command line answers bad input with one line on stderr (``python -m <cli>: error: ...``, naming the value
and what is allowed) and exit status 2, never a traceback; and its ``--help`` names it, shows the defaults and
prints its description once. The commands run in-process (``main(argv)``); nothing heavy is built before the
error."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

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
    assert lines[-1].startswith(f"python -m {prog}: error: "), err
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
          "python -m tasks.generate --task ReopenDrawer-v1")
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

    out = ["--out", str(tmp_path / "eval")]
    prog = "eval"
    fails(main, ["--checkpoint", str(tmp_path / "missing.pt"), *out], capsys, prog, "--checkpoint=", "no such file")
    fails(main, ["--checkpoint", str(junk), *out], capsys, prog, "random.pt is not a complete checkpoint archive")
    fails(main, ["--checkpoint", str(junk), "--perturbation", "bogus", *out], capsys, prog,
          "unknown perturbation factor(s) ['bogus']", "light_color")
    fails(main, ["--checkpoint", str(junk), "--episodes", "0", *out], capsys, prog,
          "--episodes: must be >= 1, got 0", one_line=False)
    fails(main, ["--checkpoint", str(junk), "--max-keyframes", "0", *out], capsys, prog,
          "--max-keyframes: must be >= 1, got 0", one_line=False)
    # checked before the checkpoint loads: a task error even though the checkpoint is junk
    fails(main, ["--checkpoint", str(junk), "--tasks", "NoSuch-v1", *out], capsys, prog,
          "--tasks: task 'NoSuch-v1' is unknown", "ReopenDrawer-v1")
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    fails(main, ["--checkpoint", str(junk), "--out", str(a_file)], capsys, prog, "--out=", "is a file")
    assert not (tmp_path / "eval").exists()


def test_colosseum_bad_input(tmp_path, capsys):
    from eval.colosseum import main

    prog = "eval.colosseum"
    fails(main, [str(tmp_path / "missing.json")], capsys, prog, "missing.json: no such file")
    not_json = tmp_path / "results.json"
    not_json.write_text("{task: ")
    fails(main, [str(not_json)], capsys, prog, "is not valid JSON")
    not_json.write_bytes(bytes(range(128, 256)))
    fails(main, [str(not_json)], capsys, prog, "is not a JSON file")
    not_json.write_text("[0.5]")
    fails(main, [str(not_json)], capsys, prog, "must hold a non-empty JSON object")
    not_json.write_text('{"A": {"none": "high"}}')
    fails(main, [str(not_json)], capsys, prog, "success rate 'high' is not a number")
    fails(main, [str(tmp_path)], capsys, prog, "no <setting>/results.json under")


# ------------------------------------------------------------------------------------------------ tasks
def test_tasks_clis_bad_output_paths(tmp_path, capsys):
    from tasks.perturbation_gallery import main as gallery
    from tasks.generate import main as generate
    from tasks.demo_gallery import main as task_gallery

    a_file = tmp_path / "a_file"
    a_file.write_text("")
    fails(gallery, ["--task", "PutBlockBack-v1", "--out", str(a_file / "sheet.png")], capsys, "tasks.perturbation_gallery",
          "sheet.png", "a file, not a folder")
    fails(gallery, ["--task", "PutBlockBack-v1", "--out", str(tmp_path)], capsys, "tasks.perturbation_gallery", "is a folder")
    fails(gallery, ["--task", "PutBlockBack-v1", "--out", "x.png", "--size", "0"], capsys, "tasks.perturbation_gallery",
          "--size: must be >= 1, got 0", one_line=False)
    fails(task_gallery, ["--out", str(a_file)], capsys, "tasks.demo_gallery", "--out=", "is a file")
    fails(task_gallery, ["--out", str(a_file / "docs")], capsys, "tasks.demo_gallery", "a file")
    fails(generate, ["--task", "ReopenDrawer-v1", "--episodes", "1", "--out", str(a_file)], capsys, "tasks.generate",
          "--out=", "is a file")
    fails(generate, ["--task", "ReopenDrawer-v1", "--out", str(tmp_path), "--episodes", "0"], capsys,
          "tasks.generate", "episodes must be >= 1, got 0")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_tasks_replay_bad_input(tmp_path, capsys):
    from tasks.replay import main

    fails(main, ["--traj-path", str(tmp_path / "seed_0000000.h5")], capsys, "tasks.replay", "no such file")
    (tmp_path / "seed_0000000.h5").write_bytes(b"")
    fails(main, ["--traj-path", str(tmp_path / "seed_0000000.h5")], capsys, "tasks.replay", "seed_0000000.json",
          "no such file")


# ------------------------------------------------------------------------------------------------ --help
REQUIRED = {"tasks.generate": {"--task"}, "tasks.perturbation_gallery": {"--task", "--out"}, "trainer.stage1": {"--config"},
            "trainer.stage2": {"--config"}, "eval": {"--checkpoint"}, "eval.colosseum": set(),
            "tasks.demo_gallery": set()}


@pytest.mark.parametrize("prog", sorted(REQUIRED))
def test_help_names_the_command_shows_defaults_and_the_description_once(prog, capsys):
    import importlib

    module = importlib.import_module("eval.__main__" if prog == "eval" else prog)
    with pytest.raises(SystemExit) as info:
        module.main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: python -m {prog} ")
    assert out.count(module.__doc__.strip().split("\n\n")[0]) == 1, "the description, once"
    options = out.split("\noptions:\n", 1)[1].split("\n\n", 1)[0]
    entries = [" ".join(e.split()) for e in re.split(r"\n(?=  -)", "\n" + options) if e.strip()]
    flags = {e.split()[0].rstrip(","): e for e in entries}
    assert "-h" in flags
    for flag, entry in flags.items():
        if flag == "-h":
            continue
        assert len(entry.split()) > 2, f"{prog} {flag} has no help"
        if flag not in REQUIRED[prog]:
            assert "default" in entry, f"{prog} {flag} does not show its default: {entry}"
    if prog.startswith("trainer."):  # the config keys, from the config dataclasses
        assert "data.tasks=[ReopenDrawer-v1, PutBlockBack-v1, RearrangeBlock-v1]" in out and "run.steps=1000" in out
        assert ("batch_size=8" if prog.endswith("1") else "windows=1") in out


def test_replay_help_is_maniskills_under_our_name(capsys):
    from tasks.replay import main

    with pytest.raises(SystemExit) as info:
        main(["--help"])
    out = capsys.readouterr().out
    assert info.value.code == 0
    assert "python -m tasks.replay" in out and "--use-env-states" in out and "default" in out


def test_help_of_eval_imports_neither_torch_nor_maniskill():
    """``python -m eval --help`` and ``python -m eval.colosseum --help`` answer before the heavy imports."""
    script = (
        "import sys\n"
        "import eval.__main__, eval.colosseum\n"
        "for main in (eval.__main__.main, eval.colosseum.main):\n"
        "    try:\n"
        "        main(['--help'])\n"
        "    except SystemExit:\n"
        "        pass\n"
        "print(sorted(m for m in ('torch', 'mani_skill', 'sapien', 'gymnasium', 'cv2') if m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "[]"
