"""`envs.runtime`: process-level settings are set by `configure()`, never by `import envs`.

Each case runs in a fresh child process (XLA reads its flags once, when JAX's backends start); none
compiles an MJX program (`envs.make` only builds the model and its host-side settle).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import pytest

import envs

ROOT = Path(__file__).resolve().parents[1]
FLAGS = envs.runtime.xla_cpu_flags()  # empty unless jaxlib 0.10


def run_child(code: str, **env: str) -> dict:
    """Runs `code` (which prints one JSON line last) in a child without XLA_FLAGS; returns that JSON."""
    child_env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "JAX_COMPILATION_CACHE_DIR")}
    child_env.update(PYTHONPATH=str(ROOT), JAX_PLATFORMS="cpu", **env)
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=child_env, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


UNCONFIGURED = """
import json, os, warnings
import envs
flags_after_import = os.environ.get("XLA_FLAGS", "")
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    envs.make("reach-v3")
    envs.make("push-v3")
try:
    envs.runtime.configure()
    error = ""
except RuntimeError as err:
    error = str(err)
print(json.dumps({"flags_after_import": flags_after_import, "warnings": [str(w.message) for w in caught], "error": error}))
"""


def test_import_sets_nothing_and_an_unconfigured_cpu_run_warns_once():
    out = run_child(UNCONFIGURED)
    assert out["flags_after_import"] == ""
    if not FLAGS:
        assert out["warnings"] == [] and out["error"] == ""
        return
    assert len(out["warnings"]) == 1 and "call envs.runtime.configure() before JAX starts" in out["warnings"][0]
    assert "called after JAX's backends started" in out["error"]
    assert all(f"XLA_FLAGS would gain --{name}" in out["error"] for name in FLAGS)


CONFIGURED = """
import json, os, warnings
import envs
envs.runtime.configure(cpu_devices=2, compile_cache=os.environ["CACHE"])
import jax
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    envs.make("reach-v3")
envs.runtime.configure(cpu_devices=2, compile_cache=None)  # settings in effect: a no-op after the start
try:
    envs.runtime.configure(cpu_devices=3)
    error = ""
except RuntimeError as err:
    error = str(err)
print(json.dumps({
    "flags": os.environ["XLA_FLAGS"].split(), "devices": len(jax.devices()), "warnings": len(caught), "error": error,
    "cache": jax.config.jax_compilation_cache_dir, "min_time": jax.config.jax_persistent_cache_min_compile_time_secs,
}))
"""


def test_configure_sets_flags_devices_and_cache_and_refuses_changes_after_the_start(tmp_path):
    out = run_child(CONFIGURED, CACHE=str(tmp_path / "cache"), XLA_FLAGS="--xla_cpu_use_fusion_emitters=true")
    assert out["devices"] == 2 and "--xla_force_host_platform_device_count=2" in out["flags"]
    if FLAGS:  # a value already in XLA_FLAGS wins; the other flag is added
        assert "--xla_cpu_use_fusion_emitters=true" in out["flags"] and "--xla_cpu_use_fusion_emitters=false" not in out["flags"]
        assert "--xla_cpu_enable_concurrency_optimized_scheduler=false" in out["flags"]
    assert out["warnings"] == 0
    assert "3 host CPU devices were asked for; JAX runs 2" in out["error"]
    assert out["cache"] == str(tmp_path / "cache") and out["min_time"] == envs.runtime.MIN_COMPILE_TIME_S


DEFAULT_CACHE = """
import json, envs, jax
envs.runtime.configure()
print(json.dumps({"cache": jax.config.jax_compilation_cache_dir}))
"""


def test_default_cache_is_mjx_maml_jax_cache_unless_jax_has_one(tmp_path):
    ours, jaxs = str(tmp_path / "ours"), str(tmp_path / "jax")
    assert run_child(DEFAULT_CACHE, MJX_MAML_JAX_CACHE=ours)["cache"] == ours
    assert run_child(DEFAULT_CACHE, MJX_MAML_JAX_CACHE=ours, JAX_COMPILATION_CACHE_DIR=jaxs)["cache"] == jaxs


def test_configure_in_a_configured_process_is_a_no_op_and_checks_its_arguments():
    flags = os.environ.get("XLA_FLAGS", "")
    envs.runtime.configure(cpu_devices=len(jax.devices("cpu")), compile_cache=None)
    assert os.environ.get("XLA_FLAGS", "") == flags
    with pytest.raises(ValueError, match="cpu_devices must be a positive integer or None; got 0"):
        envs.runtime.configure(cpu_devices=0)


XLA_LINALG = """
import json, envs
envs.runtime.configure(cpu_devices=2, compile_cache=None)
import jax, numpy as np
rng = np.random.default_rng(0)
a = rng.normal(size=(64, 15, 15)).astype(np.float32)
spd = a @ np.swapaxes(a, -1, -2) + 15 * np.eye(15, dtype=np.float32)
rhs = rng.normal(size=(64, 15)).astype(np.float32)
solve = jax.jit(jax.vmap(lambda m, r: jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(m), r)))
before = "lapack" in solve.lower(spd, rhs).as_text()
envs.runtime.use_xla_linalg_on_cpu()
solve = jax.jit(jax.vmap(lambda m, r: jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(m), r)))
after = "lapack" in solve.lower(spd, rhs).as_text()
x = np.asarray(solve(spd, rhs))
print(json.dumps({"before": before, "after": after, "residual": float(np.abs(np.einsum("bij,bj->bi", spd, x) - rhs).max())}))
"""


def test_multi_device_runs_with_big_batches_lower_cholesky_to_xla_ops_not_lapack():
    """jaxlib < 0.11's batched LAPACK kernels can hang a multi-device CPU run (`lapack_may_deadlock`): the
    rule picks the runs that hung (2 devices, 200 envs each) and not the trainer's default (20 each) or a
    single device; `use_xla_linalg_on_cpu` takes LAPACK out of the lowered program and solves alike."""
    old = envs.runtime.lapack_may_deadlock.__globals__["_jaxlib_version"]() < (0, 11)
    assert envs.runtime.lapack_may_deadlock(2, 200) is old
    assert not envs.runtime.lapack_may_deadlock(2, envs.runtime.LAPACK_SAFE_ENVS_PER_DEVICE)
    assert not envs.runtime.lapack_may_deadlock(1, 10_000)
    out = run_child(XLA_LINALG)
    assert out["before"] and not out["after"] and out["residual"] < 1e-4
