"""The device-call scripts that need no GPU: splitting the warp-lang wheel into parts that fit a call
(benchmarks/gpu_session.sh --split-warp) and carrying a training run across calls, then meta-testing it
(benchmarks/gpu_train_job.sh)."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from scripts import REPO

WHEEL = "fake_lang-1.0-py3-none-any.whl"


def split(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(REPO / "benchmarks/gpu_session.sh"), "--split-warp", *args],
                          cwd=cwd, capture_output=True, text=True)


def test_the_wheel_is_split_into_parts_that_reassemble_with_its_sha256(tmp_path):
    data = os.urandom(3_500_000)
    (tmp_path / WHEEL).write_bytes(data)
    result = split(tmp_path, str(tmp_path / WHEEL), "1000000")
    assert result.returncode == 0, result.stderr
    parts_dir = tmp_path / ".whl/warp"
    names = (parts_dir / "PARTS").read_text().split()
    assert names == ["part-00", "part-01", "part-02", "part-03"]
    assert all((parts_dir / name).stat().st_size <= 1_000_000 for name in names)
    assert b"".join((parts_dir / name).read_bytes() for name in names) == data
    assert (parts_dir / "SHA256SUMS").read_text().split() == [hashlib.sha256(data).hexdigest(), WHEEL]


@pytest.mark.parametrize("bad", ["abc", "999"])
def test_a_bad_part_size_is_refused_by_name_and_the_parts_already_split_are_kept(tmp_path, bad):
    (tmp_path / WHEEL).write_bytes(os.urandom(2_500_000))
    assert split(tmp_path, str(tmp_path / WHEEL), "1000000").returncode == 0
    before = sorted(p.name for p in (tmp_path / ".whl/warp").iterdir())
    result = split(tmp_path, str(tmp_path / WHEEL), bad)
    assert result.returncode == 2
    assert f"got '{bad}'" in result.stderr and "at least 1000000" in result.stderr
    assert sorted(p.name for p in (tmp_path / ".whl/warp").iterdir()) == before


FAKE_PYTHON = """#!{python}
# python3 for gpu_train_job.sh: `-m mjx_maml.train` / `-m mjx_maml.evaluate` are logged and faked
# ($FAKE_TRAIN_LINE is what training prints; evaluation writes eval/eval.json scoring checkpoint
# $FAKE_NEWEST), everything else runs on the real interpreter.
import json, os, sys
from pathlib import Path
args = sys.argv[1:]
if args[:2] in (["-m", "mjx_maml.train"], ["-m", "mjx_maml.evaluate"]):
    with open(os.environ["FAKE_LOG"], "a") as log:
        log.write(" ".join(args[1:]) + "\\n")
    if args[1] == "mjx_maml.train":
        print(os.environ["FAKE_TRAIN_LINE"])
    else:
        run = Path(args[args.index("--run-dir") + 1])
        (run / "eval").mkdir(exist_ok=True)
        complete = os.environ.get("FAKE_COMPLETE", "1") == "1"
        (run / "eval/eval.json").write_text(json.dumps({{"run": {{"iteration": int(os.environ["FAKE_NEWEST"])}},
                                                        "complete": complete}}))
    sys.exit(0)
os.execv({python!r}, [{python!r}, *args])
"""


@pytest.fixture()
def job(tmp_path):
    """Runs gpu_train_job.sh on tmp_path/run (config.json and checkpoints 20, 25 in it) with the fake
    python3; returns (run it with (train line, newest), the run dir, the fake's log)."""
    bin_dir, run, log = tmp_path / "bin", tmp_path / "run", tmp_path / "calls.log"
    bin_dir.mkdir()
    (bin_dir / "python3").write_text(FAKE_PYTHON.format(python=sys.executable))
    (bin_dir / "python3").chmod(0o755)
    (run / "checkpoints/20").mkdir(parents=True)
    (run / "checkpoints/25").mkdir()
    (run / "config.json").write_text("{}")

    def call(train_line: str, newest: int = 25, complete: bool = True) -> subprocess.CompletedProcess:
        env = {**os.environ, "PATH": f"{bin_dir}:{os.environ['PATH']}", "FAKE_LOG": str(log),
               "FAKE_TRAIN_LINE": train_line, "FAKE_NEWEST": str(newest), "FAKE_COMPLETE": str(int(complete))}
        return subprocess.run(["bash", str(REPO / "benchmarks/gpu_train_job.sh"), str(run), "60", "--variants 3",
                               "--task-set", "PAPER", "--iterations", "25"],
                              cwd=REPO, env=env, capture_output=True, text=True)
    return call, run, log


def test_a_run_stopped_at_its_time_budget_is_resumed_and_not_evaluated(job):
    call, run, log = job
    result = call("stopped at the time budget (60 s): 22 of 25 iterations")
    assert result.returncode == 0, result.stderr
    assert log.read_text().splitlines() == [f"mjx_maml.train --out-dir {run} --time-budget 60 --resume "
                                            "--task-set PAPER --iterations 25"]
    assert not (run / "eval").exists()


def test_a_trained_run_is_evaluated_once_and_again_after_more_training(job):
    call, run, log = job
    assert call("done: 25 iterations").returncode == 0
    assert json.loads((run / "eval/eval.json").read_text())["run"]["iteration"] == 25
    result = call("nothing to do: the run has 25 iterations")
    assert "checkpoint 25 evaluated already" in result.stdout
    assert sum(line.startswith("mjx_maml.evaluate") for line in log.read_text().splitlines()) == 1
    (run / "checkpoints/30").mkdir()  # trained on to 30 with a larger --iterations
    result = call("done: 30 iterations", newest=30)
    assert result.returncode == 0, result.stderr
    assert json.loads((run / "eval-it25/eval.json").read_text())["run"]["iteration"] == 25
    assert json.loads((run / "eval/eval.json").read_text())["run"]["iteration"] == 30
    assert "mjx_maml.evaluate --run-dir" in log.read_text().splitlines()[-1]
    assert "kept the evaluation of checkpoint 25" in result.stdout


def test_an_evaluation_stopped_at_its_time_budget_is_resumed(job):
    """An eval.json of the newest checkpoint with "complete": false (a chunked PPO baseline stopped at
    its --time-budget) is continued with --resume, until it is complete."""
    call, run, log = job
    assert call("done: 25 iterations", complete=False).returncode == 0
    result = call("nothing to do: the run has 25 iterations", complete=False)
    assert "continuing the evaluation of checkpoint 25" in result.stdout
    assert log.read_text().splitlines()[-1].endswith("--variants 3 --resume")
    call("nothing to do: the run has 25 iterations")  # this one completes it
    assert "evaluated already" in call("nothing to do: the run has 25 iterations").stdout
    assert not (run / "eval-it25").exists()
