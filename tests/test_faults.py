"""Fault injection (issue 15): bad output dirs, non-finite settings, NaNs mid-run, damaged or unfinished
checkpoints, resumes that differ or have nothing to do, and what the commands print.

All on the point-mass task set (`tests.pointmass`, a few seconds per run); the NaNs come from the
poisoned MAML-PPO algorithms of `tests.nan_algorithms`, the hanging checkpoint save from
`tests.slow_checkpoint`. (Written to run, and fail, against the code before issue 15 as well; the
later modules it imports at module level, `mjx_maml.agents.maml_config`, `mjx_maml.baseline` and
`tests.slow_checkpoint`, are newer than that code.)
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import envs
import jax
import numpy as np

from mjx_maml import evaluate, train
from mjx_maml.agents.maml_config import MAMLConfig
from mjx_maml.baseline import PPOConfig
from mjx_maml.checkpoint import Checkpointer
from tests import pointmass, slow_checkpoint  # noqa: F401  (pointmass registers test:pointmass)
from tests.test_train_resume import finalized_steps

REPO = Path(__file__).resolve().parents[1]
TINY = MAMLConfig(meta_batch_size=2, episodes_per_task=2, horizon=5, hidden_sizes=(4,))
TRAIN_ARGS = [
    "--imports", "tests.pointmass", "--task-set", "test:pointmass", "--meta-batch-size", "2", "--episodes-per-task", "2", "--horizon", "5",
    "--hidden-sizes", "4", "--cpu-devices", "1",
]
EVAL_ARGS = ["--variants", "2", "--adapt-steps", "1", "--episodes", "2", "--horizon", "6", "--ppo.steps", "1", "2"]
OUTPUTS = {"eval.json", "table.md", "adaptation.png", "learning_curves.png"}


@pytest.fixture(autouse=True)
def keep_xla_flags(monkeypatch):
    # train.main's envs.runtime.configure sets the host device count in XLA_FLAGS (before JAX's
    # backends start); keep it from leaking into later subprocesses
    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory) -> train.TrainConfig:
    """A 3-iteration point-mass run with a checkpoint every iteration (orbax keeps 2 and 3)."""
    config = train.TrainConfig(task_set="test:pointmass", iterations=3, checkpoint_every=1,
                               out_dir=tmp_path_factory.mktemp("run") / "run", maml=TINY)
    train.train(config)
    return config


def copy_run(config: train.TrainConfig, tmp_path: Path, **changes) -> train.TrainConfig:
    shutil.copytree(config.out_dir, tmp_path / "run")
    return dataclasses.replace(config, out_dir=tmp_path / "run", **changes)


def exit_code(main, argv: list[str]) -> int:
    """`main(argv)`'s exit code (0 if it returns)."""
    try:
        main(argv)
    except SystemExit as exc:
        return exc.code
    return 0


def strict_json_lines(path: Path) -> list[dict]:
    """The lines of a JSONL file, parsed with NaN / Infinity tokens rejected."""
    def reject(token):
        raise ValueError(f"{path}: non-JSON token {token}")

    return [json.loads(line, parse_constant=reject) for line in path.read_text().splitlines()]


def snapshot(directory: Path) -> dict[str, tuple[int, int]]:
    """{relative path: (size, mtime_ns)} of everything under `directory`."""
    return {str(p.relative_to(directory)): (p.stat().st_size, p.stat().st_mtime_ns) for p in directory.rglob("*")}


def must_not_run(*args, **kwargs):
    raise AssertionError("computation started before the output dir was checked")


# ------------------------------------------------------------------------------------------ out dirs
def bad_out_dirs(tmp_path: Path) -> dict[str, Path]:
    """An out dir that is a file and one under a file (both fail for root too)."""
    afile = tmp_path / "afile"
    afile.write_text("not a directory")
    return {"is a file, not a directory": afile, f"{afile} is a file, not a directory": afile / "sub"}


@pytest.mark.parametrize("case", [0, 1])
def test_train_refuses_a_file_out_dir_at_once(case, tmp_path, monkeypatch, capsys):
    message, out = list(bad_out_dirs(tmp_path).items())[case]
    monkeypatch.setattr(train, "load_algorithm", must_not_run, raising=False)
    assert exit_code(train.main, [*TRAIN_ARGS, "--iterations", "2", "--out-dir", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [err[0]] and err[0].startswith("mjx_maml.train: error: --out-dir") and message in err[0]


@pytest.mark.parametrize("case", [0, 1])
def test_evaluate_refuses_a_file_out_dir_before_computing(case, finished_run, tmp_path, monkeypatch, capsys):
    message, out = list(bad_out_dirs(tmp_path).items())[case]
    monkeypatch.setattr(evaluate, "maml_curve", must_not_run)
    argv = ["--run-dir", str(finished_run.out_dir), "--out-dir", str(out), *EVAL_ARGS]
    assert exit_code(evaluate.main, argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [err[0]] and err[0].startswith("mjx_maml.evaluate: error: --out-dir") and message in err[0]


def read_only_dir(tmp_path: Path) -> Path:
    """A directory without write permission; skips where permissions do not stop writes (root)."""
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        (locked / "probe").write_text("")
    except PermissionError:
        return locked
    pytest.skip("permission bits do not prevent writes here (running as root); the file cases cover root")


def test_unwritable_out_dirs_are_refused(finished_run, tmp_path, monkeypatch, capsys):
    locked = read_only_dir(tmp_path)
    try:
        monkeypatch.setattr(train, "load_algorithm", must_not_run, raising=False)
        monkeypatch.setattr(evaluate, "maml_curve", must_not_run)
        assert exit_code(train.main, [*TRAIN_ARGS, "--out-dir", str(locked / "run")]) == 2
        assert exit_code(evaluate.main, ["--run-dir", str(finished_run.out_dir), "--out-dir", str(locked), *EVAL_ARGS]) == 2
        err = capsys.readouterr().err
        assert f"--out-dir {locked / 'run'} cannot be created: Permission denied" in err
        assert f"--out-dir {locked} is not writable: Permission denied" in err
    finally:
        locked.chmod(0o700)


def test_prepare_output_dir_creates_and_probes(tmp_path):
    from mjx_maml import outputs

    out = outputs.prepare_output_dir(tmp_path / "a" / "b")
    assert out.is_dir() and list(out.iterdir()) == []


def test_atomic_write_keeps_the_old_file_when_the_write_fails(tmp_path):
    from mjx_maml import outputs

    path = tmp_path / "eval.json"
    outputs.atomic_write_text(path, "old")
    with pytest.raises(OSError, match="disk full"):
        with outputs.atomic_path(path) as tmp:
            tmp.write_text("half of the new")
            raise OSError("disk full")
    assert path.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["eval.json"]


# ---------------------------------------------------------------------------- non-finite settings
@pytest.mark.parametrize("args, message", [
    (["--inner-lr", "inf"], "inner_lr must be a finite number; got inf"),
    (["--outer-lr", "nan"], "outer_lr must be a finite number; got nan"),
    (["--init-log-std=-inf"], "init_log_std must be a finite number; got -inf"),
])
def test_train_rejects_non_finite_settings(args, message, tmp_path, capsys):
    assert exit_code(train.main, [*TRAIN_ARGS, "--out-dir", str(tmp_path / "run"), *args]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("args, message", [
    (["--ppo.lr", "inf"], "ppo.lr must be a finite number; got inf"),
    (["--ppo.lr", "nan"], "ppo.lr must be a finite number; got nan"),
])
def test_evaluate_rejects_non_finite_settings(args, message, finished_run, tmp_path, capsys):
    argv = ["--run-dir", str(finished_run.out_dir), "--out-dir", str(tmp_path / "eval"), *EVAL_ARGS, *args]
    assert exit_code(evaluate.main, argv) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "eval").exists()


def test_configs_reject_non_finite_values_in_any_field():
    with pytest.raises(ValueError, match="ppo.lr must be a finite number; got inf"):
        PPOConfig(lr=float("inf"))
    with pytest.raises(ValueError, match="seed must be a finite number; got nan"):
        train.TrainConfig(seed=float("nan"))
    with pytest.raises(ValueError, match="variants must be a finite number; got inf"):
        evaluate.EvalConfig(run_dir=Path("."), variants=float("inf"))
    with pytest.raises(ValueError, match="metaworld.horizon must be a finite number; got nan"):
        dataclasses.replace(evaluate.EvalConfig(run_dir=Path(".")).metaworld, horizon=float("nan"))


# ------------------------------------------------------------------------------------ NaN mid-run
@pytest.mark.parametrize("algorithm, quantity", [
    ("test-nan-params", "params.params.Dense_0.kernel has 156 non-finite values (nan)"),
    ("test-nan-grad-norm", "grad_norm is nan"),
])
def test_nan_mid_run_stops_before_saving_it(algorithm, quantity, tmp_path, capsys):
    out = tmp_path / "run"
    argv = [*TRAIN_ARGS, "--iterations", "6", "--checkpoint-every", "2", "--out-dir", str(out),
            "--algorithm", algorithm, "--imports", "tests.pointmass", "tests.nan_algorithms"]
    assert exit_code(train.main, argv) == 1
    errors = [line for line in capsys.readouterr().err.splitlines() if "error" in line]
    from tests.nan_algorithms import POISON_AT as at

    assert len(errors) == 1 and errors[0].startswith(f"mjx_maml.train: error: iteration {at}: ")
    assert quantity in errors[0] and "newest checkpoint: 2" in errors[0]
    assert [m["iteration"] for m in strict_json_lines(out / "metrics.jsonl")] == list(range(1, at))
    assert finalized_steps(out / "checkpoints") == [2]
    from mjx_maml.agents.maml import MAMLLearner
    task_set = envs.task_sets.get("test:pointmass", 0)
    learner = MAMLLearner(TINY, task_set.make_env(("reach",), TINY.envs_per_family(1)), task_set)
    checkpointer = Checkpointer(out / "checkpoints")
    state = checkpointer.restore_latest(learner.state_template())
    checkpointer.close()
    assert int(state.iteration) == 2
    assert all(np.isfinite(x).all() for x in jax.tree.leaves(state) if np.issubdtype(x.dtype, np.inexact))


# ------------------------------------------------------------------------------------- checkpoints
def truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def largest_data_file(step_dir: Path) -> Path:
    return max((step_dir / "default" / "d").iterdir(), key=lambda p: p.stat().st_size)


@pytest.mark.parametrize("damage", [
    lambda step: truncate(largest_data_file(step)),
    lambda step: (step / "default" / "manifest.ocdbt").unlink(),
], ids=["truncated", "deleted"])
def test_damaged_newest_checkpoint_falls_back_to_the_previous_one(damage, finished_run, tmp_path, capsys):
    config = copy_run(finished_run, tmp_path, resume=True, iterations=4)
    damage(config.out_dir / "checkpoints" / "3")
    original = strict_json_lines(config.out_dir / "metrics.jsonl")
    train.train(config)
    captured = capsys.readouterr()
    warnings = [line for line in captured.err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and f"checkpoint {config.out_dir / 'checkpoints' / '3'} is corrupt" in warnings[0]
    assert f"moved it to {config.out_dir / 'checkpoints' / '3.unreadable'}" in warnings[0]
    assert "resumed from checkpoint 2 (iteration 2 of 4)" in captured.err
    resumed = strict_json_lines(config.out_dir / "metrics.jsonl")
    assert [m["iteration"] for m in resumed] == [1, 2, 3, 4]

    def numbers(lines):
        return [{k: v for k, v in m.items() if not k.startswith("time/")} for m in lines]

    assert numbers(resumed[:3]) == numbers(original)  # iteration 3 recomputed from checkpoint 2 exactly
    assert finalized_steps(config.out_dir / "checkpoints") == [3, 4]


def cli_env(**extra: str) -> dict[str, str]:
    """The environment of a command-line subprocess: this checkout, the point mass, CPU."""
    return {**os.environ, "PYTHONPATH": str(REPO), "JAX_PLATFORMS": "cpu",
            **extra}


def run_cli(*args: str, **kwargs) -> subprocess.CompletedProcess:
    """`python -m <args>` in a subprocess (`cli_env`), with text output captured."""
    return subprocess.run([sys.executable, "-m", *args], env=cli_env(), cwd=REPO, capture_output=True, text=True, **kwargs)


def test_unreadable_checkpoints_give_one_line_not_tensorstore_dumps(finished_run, tmp_path):
    """A deleted manifest makes orbax's error carry TensorStore's whole spec (~2000 characters); garbage
    array metadata makes its abandoned reads print asyncio tracebacks and specs from other threads.
    Neither may show: one short line names the newest checkpoint."""
    config = copy_run(finished_run, tmp_path)
    (config.out_dir / "checkpoints" / "3" / "default" / "manifest.ocdbt").unlink()
    (config.out_dir / "checkpoints" / "2" / "default" / "array_metadatas" / "process_0").write_bytes(b"garbage")
    run = run_cli("mjx_maml.train", *TRAIN_ARGS, "--iterations", "4", "--checkpoint-every", "1", "--out-dir",
                  str(config.out_dir), "--resume", timeout=300)
    assert run.returncode == 2
    assert run.stderr.strip().splitlines() == [run.stderr.strip()], run.stderr[-3000:]
    assert len(run.stderr) < 800 and "tensorstore_spec" not in run.stderr, run.stderr  # the old message: ~2000
    assert run.stderr.startswith(f"mjx_maml.train: error: --resume: checkpoint {config.out_dir / 'checkpoints' / '3'} "
                                 "is corrupt or incompatible (ValueError: NOT_FOUND")
    assert run.stderr.strip().endswith("the 1 older one(s) failed too")


ABANDONED_READS = """
import asyncio, sys
import tensorstore as ts
from mjx_maml.checkpoint import StderrCapture, retire_abandoned_reads

async def fails():
    raise ValueError("a read that failed too")

async def restore():  # as orbax's does: the first failure ends the loop, the other reads are left
    promise, read = ts.Promise.new()
    left = [asyncio.ensure_future(fails()), asyncio.ensure_future(wait(read))]
    await asyncio.sleep(0.01)
    return promise, left

async def wait(read):
    return await read

loop = asyncio.new_event_loop()
promise, left = loop.run_until_complete(restore())
loop.close()
if sys.argv[1] == "retire":
    with StderrCapture():  # as Checkpointer.restore does: cancelling a read prints at once
        retire_abandoned_reads()
promise.set_result(1)  # a read in flight completes later
print("done", flush=True)
"""


@pytest.mark.parametrize("retire", [False, True])
def test_abandoned_reads_print_nothing_later(retire):
    """What a failed orbax restore leaves on its closed event loop (a failed task, a TensorStore read
    still in flight) prints "Event loop is closed", "Task exception was never retrieved" and "Task
    was destroyed" later, at exit at the latest, unless `retire_abandoned_reads` ends it. (The CI
    run of 2026-12-15 failed on such a late print from the restore of a damaged checkpoint.)"""
    run = subprocess.run([sys.executable, "-c", ABANDONED_READS, "retire" if retire else "keep"], env=cli_env(),
                         cwd=REPO, capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and run.stdout == "done\n", run.stderr
    if retire:
        assert run.stderr == ""
    else:
        for late in ("Event loop is closed", "Task exception was never retrieved", "Task was destroyed"):
            assert late in run.stderr, run.stderr


def test_kill_during_a_checkpoint_write_then_resume(tmp_path):
    """SIGKILL while checkpoint 4 is written (orbax has written `4.orbax-checkpoint-tmp-*`, not yet
    renamed it): the resume continues from checkpoint 2 and reproduces the uninterrupted run."""
    args = ["mjx_maml.train", *TRAIN_ARGS, "--iterations", "6", "--checkpoint-every", "2", "--imports",
            "tests.pointmass", "tests.slow_checkpoint"]
    reference = run_cli(*args, "--out-dir", str(tmp_path / "reference"), timeout=300)
    assert reference.returncode == 0, reference.stderr[-2000:]

    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", *args, "--out-dir", str(killed)], cwd=REPO,
                            env=cli_env(**{slow_checkpoint.HANG_SAVE_VAR: "4"}), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    while not (killed / "checkpoints" / "hanging-4").exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert finalized_steps(killed / "checkpoints") == [2]
    assert [p.name.split(".")[0] for p in (killed / "checkpoints").glob("4.orbax-checkpoint-tmp*")] == ["4"]
    (killed / "checkpoints" / "hanging-4").unlink()

    resumed = run_cli(*args, "--out-dir", str(killed), "--resume", timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert "resumed from checkpoint 2 (iteration 2 of 6)" in resumed.stderr

    def numbers(path):
        return [{k: v for k, v in m.items() if not k.startswith("time/")} for m in strict_json_lines(path)]

    assert numbers(killed / "metrics.jsonl") == numbers(tmp_path / "reference" / "metrics.jsonl")
    assert finalized_steps(killed / "checkpoints") == [4, 6]


# ------------------------------------------------------------------------------------------ resume
def test_resume_names_the_differing_nested_field(finished_run, tmp_path):
    config = copy_run(finished_run, tmp_path, resume=True, maml=dataclasses.replace(TINY, outer_lr=0.003))
    with pytest.raises(ValueError, match=r"differs from the saved run's: maml\.outer_lr: saved 0\.01, now 0\.003$"):
        train.train(config)


@pytest.mark.parametrize("iterations", [3, 2])
def test_resume_with_nothing_to_do_says_so_and_touches_nothing(iterations, finished_run, tmp_path, capsys):
    config = copy_run(finished_run, tmp_path, resume=True, iterations=iterations)
    before = snapshot(config.out_dir)
    argv = [*TRAIN_ARGS, "--iterations", str(iterations), "--checkpoint-every", "1", "--out-dir", str(config.out_dir),
            "--resume"]
    assert exit_code(train.main, argv) == 0
    assert capsys.readouterr().out.strip() == (
        f"nothing to do: the run in {config.out_dir} has 3 iterations (checkpoint 3) and --iterations {iterations} "
        "asks for no more; pass --iterations N > 3 to continue it"
    )
    assert snapshot(config.out_dir) == before


# ----------------------------------------------------------------------------- progress, summaries
def test_train_prints_a_summary_and_no_warp_notice(tmp_path):
    run = run_cli("mjx_maml.train", *TRAIN_ARGS, "--iterations", "2", "--out-dir", str(tmp_path / "run"), timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "Failed to import" not in run.stdout + run.stderr
    summary = run.stdout.strip().splitlines()[-1]
    assert summary.startswith("done: 2 iterations (2 in this call) of maml on test:pointmass, post_success ")
    assert summary.endswith(f"outputs in {tmp_path / 'run'} (config.json, metrics.jsonl, tb/, checkpoints/)")


@pytest.mark.parametrize("requested", [False, True])
def test_warp_notice_only_when_the_warp_backend_is_requested(requested):
    code = "from mjx_maml import cli; cli.import_envs(); print('imported')"
    notice = ("Failed to import warp:", "Failed to import mujoco_warp:")
    run = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120,
                         env=cli_env(MJX_GPU_DEFAULT_WARP=str(requested).lower()))
    assert run.returncode == 0 and run.stdout.endswith("imported\n"), run.stderr[-2000:]
    notices = [line for line in run.stdout.splitlines() if line.startswith(notice)]
    # MJX prints them only where warp-lang is missing, and then only if its warp backend is asked for.
    warp_missing = importlib.util.find_spec("warp") is None
    assert len(notices) == (2 if requested and warp_missing else 0)


def test_evaluate_reports_progress_writes_atomically_and_ends_with_a_summary(finished_run, tmp_path, monkeypatch, capsys):
    replaced = []
    replace = os.replace
    monkeypatch.setattr(os, "replace", lambda src, dst: (replaced.append((Path(src), Path(dst))), replace(src, dst))[1])
    out = tmp_path / "eval"
    assert exit_code(evaluate.main, ["--run-dir", str(finished_run.out_dir), "--out-dir", str(out), *EVAL_ARGS]) == 0
    captured = capsys.readouterr()
    for stage in (f"loading the run in {finished_run.out_dir}", "maml curve: compiling one call over 2 tasks",
                  "maml curve: compiled in", "maml reach: success (return) k=0 ", "wrote", "PPO baseline: compiled in",
                  "PPO reach: success (return) k=0 ", "wrote eval.json, table.md, adaptation.png, learning_curves.png"):
        assert f"mjx_maml.evaluate: {stage}" in captured.err
    assert "maml all: success (return) k=0 " in captured.err and ", k=1 " in captured.err
    summary = captured.out.strip().splitlines()[-1]
    assert summary.startswith(f"done: {finished_run.out_dir} (iteration 3) on 1 test families, success over all: "
                              "PPO 1 steps")
    assert f"; outputs in {out} (" in summary
    assert {dst.name for _, dst in replaced} >= OUTPUTS
    assert all(src.parent == dst.parent == out for src, dst in replaced if dst.name in OUTPUTS)
    assert json.loads((out / "eval.json").read_text())["complete"] is True


def test_interrupted_evaluation_keeps_the_meta_learner_results(finished_run, tmp_path, monkeypatch, capsys):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(evaluate, "ppo_curve", interrupted)
    out = tmp_path / "eval"
    with pytest.raises((SystemExit, KeyboardInterrupt)) as exc:  # KeyboardInterrupt: not handled (must not end pytest)
        evaluate.main(["--run-dir", str(finished_run.out_dir), "--out-dir", str(out), *EVAL_ARGS])
    assert exc.type is SystemExit and exc.value.code == 130
    assert "interrupted" in capsys.readouterr().err
    result = json.loads((out / "eval.json").read_text())
    assert result["complete"] is False and "ppo" not in result
    assert result["maml"]["steps"] == [0, 1] and result["maml"]["success"]["reach"][1]["n"] == 2
    assert "Partial results" in (out / "table.md").read_text()


# -------------------------------------------------------------------------------------------- help
def test_commands_import_nothing_heavy_before_parsing():
    code = ("import sys, mjx_maml.train, mjx_maml.evaluate, mjx_maml.render, mjx_maml.export; "
            "print(sorted(m for m in ('jax', 'envs', 'orbax', 'tensorboardX', 'matplotlib', 'mujoco', 'PIL', 'imageio', 'av') if m in sys.modules))")
    run = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=60, env=cli_env())
    assert run.stdout.strip() == "[]", run.stderr[-2000:]


@pytest.mark.parametrize("module, listed", [
    ("mjx_maml.train", ["ML1:<task>", "MT1:<task>", "ML10", "MT10", "PAPER", *envs.TASK_NAMES]),
    ("mjx_maml.evaluate", ["variants", "metaworld", "Meta-World's metalearning_evaluation", "adam", "sgd"]),
    ("mjx_maml.render", ["topview, corner, corner2, corner3, behindGripper, gripperPOV (Meta-World's) and default", "--adapt-steps",
                         "--variant", "--horizon", "--size INT INT", "--formats"]),
])
def test_help_lists_the_choices(module, listed):
    """(How long --help takes is measured by benchmarks/cli_help.py.)"""
    run = run_cli(module, "--help", timeout=60)
    assert run.returncode == 0, run.stderr[-2000:]
    text = " ".join(run.stdout.split())
    missing = [name for name in listed if name not in text]
    assert not missing, missing


def test_help_listing_matches_the_envs():
    """--help's task families are the envs', and a task set is said to be unavailable exactly when it is."""
    import envs.task_sets

    from mjx_maml import cli

    assert cli.META_WORLD_TASKS == envs.TASK_NAMES
    assert cli.IMPL_CHOICES == envs.impls.CHOICES
    assert cli.MIXED_STEP_CHOICES == envs.task_sets.MIXED_STEPS
    for name, summary in cli.TASK_SETS.items():
        try:
            envs.task_sets.get(name.replace("<task>", "reach-v3"), seed=0)
            available = True
        except ValueError as err:
            assert "not implemented yet" in str(err)
            available = False
        assert ("not available yet" not in summary) == available, name
