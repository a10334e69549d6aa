"""Process-level settings: XLA:CPU flags, host CPU devices, JAX's compilation cache, the brax patch.

Importing `envs` changes none of these. A program (a CLI's `main`, a test session's conftest.py, a
benchmark script) calls `configure()` once, before anything starts JAX's backends (the first
computation, `jax.devices()`, an env's construction): XLA reads its flags when the backends start, so
flags set later have no effect, and `configure` raises rather than pretend otherwise.

    import envs.runtime
    envs.runtime.configure()                 # XLA:CPU flags + the compile cache at the default directory
    envs.runtime.configure(cpu_devices=2)    # also 2 host CPU devices (e.g. to split a meta-batch)

`envs.make` warns once when it builds an env on a CPU backend whose flags were never set.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import io
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

import jax
import numpy as np

DEVICE_COUNT_FLAG = "xla_force_host_platform_device_count"
DEFAULT_CACHE = "default"  # `configure(compile_cache=DEFAULT_CACHE)`: `default_compile_cache_dir()`
CACHE_DIR_VAR = "MJX_MAML_JAX_CACHE"
MIN_COMPILE_TIME_S = 1.0  # compiles shorter than this are not cached (JAX's own default)

_warned_unconfigured = False

# mujoco.mjx prints these two lines (to stdout, with `print`) on import when warp-lang is missing;
# they matter only to its warp backend, which MJX picks only where MJX_GPU_DEFAULT_WARP=true asks
# for it (the envs never pass impl="warp").
WARP_NOTICES: tuple[str, ...] = ("Failed to import warp:", "Failed to import mujoco_warp:")


def warp_requested() -> bool:
    """Whether MJX is asked to pick its warp backend (`MJX_GPU_DEFAULT_WARP=true`)."""
    return os.environ.get("MJX_GPU_DEFAULT_WARP", "").lower() == "true"


def import_mjx_quietly() -> None:
    """Imports `mujoco.mjx` with its `Failed to import warp` notices dropped from stdout (other output
    passes through), unless the warp backend is requested; a no-op once mujoco.mjx is imported.
    `envs` calls it on import, before any of its modules imports MJX."""
    if "mujoco.mjx" in sys.modules or warp_requested():
        return
    captured = io.StringIO()
    try:
        with contextlib.redirect_stdout(captured):
            import mujoco.mjx  # noqa: F401
    finally:
        kept = [line for line in captured.getvalue().splitlines(keepends=True) if not line.startswith(WARP_NOTICES)]
        sys.stdout.write("".join(kept))


def _jaxlib_version() -> tuple[int, ...] | None:
    try:
        return tuple(int(p) for p in importlib.metadata.version("jaxlib").split(".")[:2])
    except (importlib.metadata.PackageNotFoundError, ValueError):
        return None


def xla_cpu_flags() -> dict[str, str]:
    """The XLA:CPU flags `configure` sets for this jaxlib: {flag name: value}; empty unless jaxlib 0.10.

    - `--xla_cpu_use_fusion_emitters=false`: with the fusion emitters (jaxlib 0.10's default) MJX's
      forward kinematics runs ~200x slower on CPU (measured: 27 ms vs 0.14 ms per kinematics call
      for the Sawyer scene on a 2-core EPYC).
    - `--xla_cpu_enable_concurrency_optimized_scheduler=false`: with that scheduler, executing one
      device's scanned env step vmapped over >= 448 envs deadlocks (every XLA thread parked, 0 %
      CPU; benchmarks/RESULTS.md §1); without it the same program runs at 512 and 4096 envs at the
      same speed as in chunks of 128. The batch split over several host devices still deadlocks at
      256 envs per device, which `lax.map` chunks route around.

    Both flags only affect CPU code generation. Later XLA releases removed the first and abort on
    unknown flags, so they are set for jaxlib 0.10 only.
    """
    if _jaxlib_version() != (0, 10):
        return {}
    return {"xla_cpu_use_fusion_emitters": "false", "xla_cpu_enable_concurrency_optimized_scheduler": "false"}


def _flag_names(flags: str) -> set[str]:
    return {f.lstrip("-").split("=", 1)[0] for f in flags.split()}


def missing_cpu_flags() -> list[str]:
    """The flags of `xla_cpu_flags()` that XLA_FLAGS does not set (any value counts as set)."""
    present = _flag_names(os.environ.get("XLA_FLAGS", ""))
    return [name for name in xla_cpu_flags() if name not in present]


def backends_started() -> bool:
    """Whether JAX has created its backends (from then on XLA_FLAGS changes have no effect)."""
    from jax._src import xla_bridge  # JAX exposes no public query for this

    return bool(xla_bridge.backends_are_initialized())


def default_compile_cache_dir() -> str:
    """$MJX_MAML_JAX_CACHE, or ~/.cache/mjx_maml/jax: the cache the tests, CLIs and benchmarks share."""
    return os.environ.get(CACHE_DIR_VAR, str(Path.home() / ".cache" / "mjx_maml" / "jax"))


def enable_compile_cache(path: str | os.PathLike[str], min_compile_time_s: float = MIN_COMPILE_TIME_S) -> None:
    """Turns on JAX's persistent compilation cache in directory `path` for compiles of >= `min_compile_time_s` s.

    MJX programs take 10-60 s to compile on CPU; with the cache a rerun with the same shapes loads them.
    May be called at any time (it applies to later compiles).
    """
    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", float(min_compile_time_s))


def _xla_flags_with(cpu_devices: int | None) -> str:
    """XLA_FLAGS with the CPU flags added where unset and the host device count set to `cpu_devices`."""
    flags = os.environ.get("XLA_FLAGS", "").split()
    present = _flag_names(" ".join(flags))
    flags += [f"--{name}={value}" for name, value in xla_cpu_flags().items() if name not in present]
    if cpu_devices is not None:
        flags = [f for f in flags if f.lstrip("-").split("=", 1)[0] != DEVICE_COUNT_FLAG]
        flags.append(f"--{DEVICE_COUNT_FLAG}={cpu_devices}")
    return " ".join(flags)


# The most envs per host device a multi-device CPU run steps with jaxlib's LAPACK kernels
# (`lapack_may_deadlock`): the trainer's default, 20 per device on 2 devices, ran in every session and CI
# run; 200 per device (`--preset large`, 2 devices) hung 3 times in 3 on the 2-core CPU (2026-12-23).
LAPACK_SAFE_ENVS_PER_DEVICE = 20


def lapack_may_deadlock(host_devices: int, envs_per_device: int) -> bool:
    """Whether a run on `host_devices` CPU devices stepping `envs_per_device` MJX envs on each can hang in
    jaxlib's batched LAPACK kernels (Cholesky, triangular solve: MJX factorises one Hessian per env).

    Below jaxlib 0.11 those kernels split a batch over XLA's intra-op thread pool and wait for it from a
    pool thread (`ParallelBatchMap`; 0.11 runs the batch inline). With several host devices, each
    device's kernel can hold a pool thread while it waits for the others', and the process stops with
    no error: on the 2-core CPU with 2 host devices and 200 envs per device it did every time. Runs
    where this is True should call `use_xla_linalg_on_cpu` (the trainer does), which costs the trainer's
    default iteration 1.8x on that CPU (19 vs 10.5 s): so only above LAPACK_SAFE_ENVS_PER_DEVICE."""
    version = _jaxlib_version()
    return (host_devices > 1 and envs_per_device > LAPACK_SAFE_ENVS_PER_DEVICE
            and version is not None and version < (0, 11))


def use_xla_linalg_on_cpu() -> None:
    """Lowers `lax.linalg.cholesky` and `triangular_solve` on the CPU to XLA's own HLO ops (expanded into
    plain loops by XLA:CPU) instead of the LAPACK calls of `lapack_may_deadlock`. For the whole
    process, from the next lowering on; idempotent. A matrix that is not positive definite gives NaN
    under LAPACK but unspecified values under XLA's op (MJX factorises only positive-definite ones: the
    mass matrix and the Newton solver's Hessian)."""
    from jax._src.interpreters import mlir
    from jax._src.lax import linalg

    mlir.register_lowering(linalg.cholesky_p, linalg._cholesky_lowering, platform="cpu")
    mlir.register_lowering(linalg.triangular_solve_p, linalg._triangular_solve_lowering, platform="cpu")


def configure(cpu_devices: int | None = None, compile_cache: str | os.PathLike[str] | None = DEFAULT_CACHE) -> None:
    """Sets the process-level settings; call it before anything starts JAX's backends.

    Args:
      cpu_devices: host CPU devices XLA creates (`--xla_force_host_platform_device_count`, replacing a
        value already in XLA_FLAGS); None leaves the count as it is (1 unless XLA_FLAGS sets it).
        Unused where JAX runs on a GPU.
      compile_cache: JAX's persistent compilation cache directory; `DEFAULT_CACHE` (the default):
        `default_compile_cache_dir()` unless JAX already has a cache directory (e.g. from
        $JAX_COMPILATION_CACHE_DIR), which is kept; None or "": the cache is left as it is.

    The XLA:CPU flags of `xla_cpu_flags()` are added to XLA_FLAGS (a value already in XLA_FLAGS wins).
    Calling it again with settings already in effect is a no-op, also after the backends started.

    Raises:
      ValueError: if cpu_devices is not a positive integer.
      RuntimeError: if JAX's backends already started and the call would change XLA_FLAGS or the
        host device count (the change could have no effect); it names what would change.
    """
    if cpu_devices is not None and (not isinstance(cpu_devices, int) or isinstance(cpu_devices, bool) or cpu_devices < 1):
        raise ValueError(f"cpu_devices must be a positive integer or None; got {cpu_devices!r}")
    if backends_started():
        problems = [f"XLA_FLAGS would gain --{name}" for name in missing_cpu_flags()]
        if cpu_devices is not None and len(jax.devices("cpu")) != cpu_devices:
            problems.append(f"{cpu_devices} host CPU devices were asked for; JAX runs {len(jax.devices('cpu'))}")
        if problems:
            raise RuntimeError(
                "envs.runtime.configure() was called after JAX's backends started, where XLA flags have no "
                f"effect ({'; '.join(problems)}): call it first thing, before any JAX computation"
            )
    else:
        os.environ["XLA_FLAGS"] = _xla_flags_with(cpu_devices)
    if compile_cache == DEFAULT_CACHE:
        if not jax.config.jax_compilation_cache_dir:
            enable_compile_cache(default_compile_cache_dir())
    elif compile_cache:
        enable_compile_cache(compile_cache)


def warn_if_unconfigured() -> None:
    """Warns once per process if envs run on a CPU backend without `xla_cpu_flags()` (see `configure`)."""
    global _warned_unconfigured
    if _warned_unconfigured or not missing_cpu_flags() or jax.default_backend() != "cpu":
        return
    _warned_unconfigured = True
    warnings.warn(
        f"JAX runs on the CPU without the XLA flags {', '.join(missing_cpu_flags())} (MJX's kinematics runs "
        "~200x slower and large vmapped batches can deadlock): call envs.runtime.configure() before JAX "
        "starts (first thing in main, or in conftest.py)",
        RuntimeWarning,
        stacklevel=3,
    )


def _device_put_replicated(x, devices: Sequence[jax.Device]):
    """JAX's documented drop-in for the removed `jax.device_put_replicated`: a leading device axis."""
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    sharding = NamedSharding(Mesh(np.asarray(devices), ("replica",)), PartitionSpec("replica"))
    return jax.device_put(jax.tree.map(lambda a: np.stack([np.asarray(a)] * len(devices)), x), sharding)


def install_brax_compat() -> None:
    """Restores `jax.device_put_replicated` (removed in JAX 0.10), which brax 0.14.2's `ppo.train` calls.

    Sets the attribute only where this JAX lacks it; a no-op on JAX versions that still have it.
    """
    try:
        jax.device_put_replicated  # noqa: B018
    except AttributeError:
        jax.device_put_replicated = _device_put_replicated
