"""One vmap over more than 448 envs runs on XLA:CPU (benchmarks/RESULTS.md §1, the batch-size cliff).

Under jaxlib 0.10 the scanned env step vmapped over >= 448 envs deadlocked in execution until
`envs.runtime.configure()` turned off XLA:CPU's concurrency-optimized scheduler. The program runs in a
child process, so a deadlock fails the test at its timeout instead of hanging the suite; the child
starts without XLA_FLAGS, so the flags it runs with are the ones `configure()` sets.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import envs.runtime

ROOT = Path(__file__).resolve().parents[1]
BATCH = 512
STEPS = 10
TIMEOUT_S = 300

CHILD = f"""
import os
import envs
envs.runtime.configure(compile_cache=None)
import jax, numpy as np
print("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))
env = envs.VectorEnv(("push-v3",), {BATCH})
tasks = envs.sample_tasks(jax.random.PRNGKey(0), "push-v3", {BATCH}, goal_observable=True)
state = jax.jit(env.reset)(jax.random.PRNGKey(0), tasks)
actions = jax.random.uniform(jax.random.PRNGKey(1), ({STEPS}, {BATCH}, 4), minval=-1.0, maxval=1.0)
run = jax.jit(lambda s, a: jax.lax.scan(lambda s, a_t: (env.step(s, a_t), None), s, a)[0])
state = jax.block_until_ready(run(state, actions))
assert np.isfinite(np.asarray(state.reward)).all()
print("ran", state.reward.shape)
"""


def test_one_vmap_over_512_envs_steps_without_deadlock():
    env = {**{k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}, "PYTHONPATH": str(ROOT), "JAX_PLATFORMS": "cpu"}
    try:
        proc = subprocess.run([sys.executable, "-c", CHILD], cwd=ROOT, env=env, capture_output=True, text=True, timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        raise AssertionError(f"{STEPS} steps of one vmap over {BATCH} push-v3 envs did not finish in {TIMEOUT_S} s (XLA:CPU deadlock?)") from None
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert f"ran ({BATCH},)" in proc.stdout
    flags = next(line for line in proc.stdout.splitlines() if line.startswith("XLA_FLAGS"))
    for name, value in envs.runtime.xla_cpu_flags().items():  # jaxlib 0.10: the scheduler flag is under test
        assert f"--{name}={value}" in flags.split(), flags
