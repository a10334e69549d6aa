"""`python -m mjx_maml.train`: SIGKILL mid-run + --resume reproduces an uninterrupted run exactly."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path


REPO = Path(__file__).resolve().parents[1]
ARGS = [
    "--imports", "tests.pointmass", "--task-set", "test:pointmass", "--seed", "7", "--iterations", "60", "--checkpoint-every", "5",
    "--meta-batch-size", "2", "--episodes-per-task", "2", "--horizon", "10", "--hidden-sizes", "8",
]


def env_vars(cache_dir: Path) -> dict[str, str]:
    return {
        **os.environ,
        "PYTHONPATH": str(REPO),
        "JAX_PLATFORMS": "cpu",
        "JAX_COMPILATION_CACHE_DIR": str(cache_dir),
        "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0",
    }


def train_cmd(out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "mjx_maml.train", *ARGS, "--out-dir", str(out), *extra]


def finalized_steps(checkpoints: Path) -> list[int]:
    return sorted(int(p.name) for p in checkpoints.glob("*") if p.name.isdigit()) if checkpoints.exists() else []


def deterministic(metrics_path: Path) -> list[dict]:
    """metrics.jsonl without the host wall-clock `time/` keys."""
    lines = [json.loads(line) for line in metrics_path.read_text().splitlines()]
    return [{k: v for k, v in line.items() if not k.startswith("time/")} for line in lines]


def test_sigkill_then_resume_matches_uninterrupted_run(tmp_path):
    env = env_vars(tmp_path / "jax_cache")
    reference = tmp_path / "reference"
    subprocess.run(train_cmd(reference), env=env, cwd=REPO, check=True, capture_output=True, timeout=120)

    killed = tmp_path / "killed"
    proc = subprocess.Popen(train_cmd(killed), env=env, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not finalized_steps(killed / "checkpoints") and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()[-2000:]
    steps = finalized_steps(killed / "checkpoints")
    assert steps and steps[-1] < 60
    assert len(deterministic(killed / "metrics.jsonl")) < 60

    resumed = subprocess.run(train_cmd(killed, "--resume"), env=env, cwd=REPO, capture_output=True, timeout=120)
    assert resumed.returncode == 0, resumed.stderr.decode()[-2000:]
    expected = deterministic(reference / "metrics.jsonl")
    assert [line["iteration"] for line in expected] == list(range(1, 61))
    assert deterministic(killed / "metrics.jsonl") == expected
    assert finalized_steps(killed / "checkpoints")[-1] == 60


def test_cli_rejects_bad_values_with_a_message():
    run = subprocess.run(
        [sys.executable, "-m", "mjx_maml.train", "--inner-lr", "-1"], cwd=REPO, capture_output=True, timeout=60,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )
    assert run.returncode == 2
    assert "inner_lr must be > 0; got -1" in run.stderr.decode()


def test_time_budget_stops_with_a_checkpoint_and_resume_continues_exactly(tmp_path):
    """--time-budget (here far below one iteration) stops after one iteration per call, saves a
    checkpoint there although --checkpoint-every is 5, and --resume calls reproduce the uninterrupted run:
    the second repeats the command, the third names only the run dir and its budget (the rest is the
    saved run's)."""
    env = env_vars(tmp_path / "jax_cache")
    reference = tmp_path / "reference"
    short = ["--iterations", "3"]
    subprocess.run(train_cmd(reference, *short), env=env, cwd=REPO, check=True, capture_output=True, timeout=120)
    budgeted = tmp_path / "budgeted"
    alone = [sys.executable, "-m", "mjx_maml.train", "--out-dir", str(budgeted), "--resume", "--time-budget", "1e-6"]
    for call, cmd in enumerate([train_cmd(budgeted, *short, "--time-budget", "1e-6"),
                                train_cmd(budgeted, *short, "--time-budget", "1e-6", "--resume"), alone], start=1):
        run = subprocess.run(cmd, env=env, cwd=REPO, capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stderr[-2000:]
        assert len(deterministic(budgeted / "metrics.jsonl")) == call
        assert finalized_steps(budgeted / "checkpoints")[-1] == call
        if call < 3:
            assert f"stopped at the time budget (1e-06 s): {call} of 3 iterations (1 in this call)" in run.stdout
            assert "continue with --resume" in run.stdout
        else:
            assert "done: 3 iterations (1 in this call)" in run.stdout
    assert deterministic(budgeted / "metrics.jsonl") == deterministic(reference / "metrics.jsonl")


def test_time_budget_must_not_be_negative():
    run = subprocess.run(
        [sys.executable, "-m", "mjx_maml.train", "--time-budget", "-5"], cwd=REPO, capture_output=True, timeout=60,
        env={**os.environ, "PYTHONPATH": str(REPO), "COLUMNS": "200"},  # tyro boxes the message to the width
    )
    assert run.returncode == 2
    assert "time_budget must be >= 0 seconds (0: none); got -5.0" in run.stderr.decode()
    multi = subprocess.run(
        [sys.executable, "-m", "mjx_maml.train", "--time-budget", "60", "--num-processes", "2",
         "--coordinator-address", "localhost:1234"], cwd=REPO, capture_output=True, timeout=60,
        env={**os.environ, "PYTHONPATH": str(REPO), "COLUMNS": "200"},
    )
    assert multi.returncode == 2
    assert "time_budget works in single-process runs only; got 60 s with num_processes 2" in multi.stderr.decode()
