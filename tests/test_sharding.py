"""The meta-batch split over devices (jax.sharding / shard_map) and over processes (jax.distributed).

Each configuration runs in a fresh process (tests/sharding_worker.py): XLA's host device count and
jax.distributed must be set up before JAX starts.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def run_worker(*args: str, timeout: float = 300) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [sys.executable, "-m", "tests.sharding_worker", *args],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )


def result(proc: subprocess.Popen, timeout: float = 300) -> dict:
    out, err = proc.communicate(timeout=timeout)
    assert proc.returncode == 0, err[-3000:]
    return json.loads(out.strip().splitlines()[-1])


def test_two_host_devices_split_the_batch_and_match_one_device():
    one = result(run_worker("--devices", "1", "--cpu-devices", "2"))
    two = result(run_worker("--devices", "2", "--cpu-devices", "2"))
    assert one["n_devices"] == 1 and two["n_devices"] == 2
    # Each device steps half of the 2 families x 4 tasks x 2 episodes, and theta stays replicated.
    assert one["device_batch"] == 16 and two["device_batch"] == 8
    assert two["params_sharding_devices"] == 2 and two["params_fully_replicated"]
    for a, b in zip(one["params"], two["params"]):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(one["post_return"], two["post_return"], rtol=1e-5)


def test_the_trpo_outer_step_splits_over_devices_like_one_device():
    """The default settings' TRPO step: gradients and Fisher-vector products averaged over 2 devices.
    Conjugate gradient in float32 amplifies the rounding differences of the two reductions (measured:
    3e-3 relative in the params after one step), so params agree to 2e-2; the rollouts before the
    step agree to float rounding."""
    one = result(run_worker("--devices", "1", "--cpu-devices", "2", "--settings", "default"))
    two = result(run_worker("--devices", "2", "--cpu-devices", "2", "--settings", "default"))
    assert two["params_sharding_devices"] == 2 and two["params_fully_replicated"]
    np.testing.assert_allclose(one["post_return"], two["post_return"], rtol=1e-5)
    for a, b in zip(one["params"], two["params"]):
        np.testing.assert_allclose(a, b, rtol=2e-2, atol=1e-4)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_processes_with_jax_distributed_agree():
    address = f"127.0.0.1:{free_port()}"
    procs = [
        run_worker("--coordinator", address, "--num-processes", "2", "--process-id", str(i)) for i in range(2)
    ]
    first, second = (result(p) for p in procs)
    assert first["process_count"] == second["process_count"] == 2
    assert first["n_devices"] == 2 and first["device_batch"] == 8
    for a, b in zip(first["params"], second["params"]):
        np.testing.assert_array_equal(a, b)
    single = result(run_worker("--devices", "1"))
    for a, b in zip(first["params"], single["params"]):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
