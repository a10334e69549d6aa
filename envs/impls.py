"""The physics implementations an env can run on: MJX's JAX one and MuJoCo Warp (`impl=`).

    envs.make("push-v3", impl="warp")        # MuJoCo Warp's kernels, through mujoco-mjx's FFI
    envs.VectorEnv(("push-v3",), 8, impl="warp")
    envs.task_sets.get("ML1:push-v3", impl="warp")

- "jax" (the default of `envs.make`, `envs.VectorEnv` and `envs.task_sets.get`): MJX's JAX
  implementation, on any JAX backend.
- "warp": MuJoCo Warp (bundled with mujoco-mjx >= 3.17, kernels from warp-lang, `pip install
  'mjx_maml[warp]'`): the same model, reset, step, observation and reward, with the physics (the
  5 substeps of a step and the kinematics of a reset) run by Warp's kernels as a jittable,
  vmappable FFI call, on a CUDA GPU or, slowly, on the CPU (envs/warp_physics.py).
- "auto" (the command lines' default, `--impl auto`): "warp" where JAX runs on a GPU and warp-lang
  is installed, "jax" otherwise (`resolve`).

Same API and semantics: an env's `reset`/`step` take and return the same `State`; `State.data` is
an `mjx.Data` of the chosen implementation (its contact arrays under "warp" hold every world's
contacts together, see envs/warp_physics.py). Numbers agree to float32 round-off over a few steps
and drift apart over longer rollouts (tests/test_warp_impl.py, benchmarks/RESULTS.md §4).
"""

from __future__ import annotations

import importlib.util

IMPLS: tuple[str, ...] = ("jax", "warp")  # what an env runs on
CHOICES: tuple[str, ...] = IMPLS + ("auto",)  # what a caller may ask for
INSTALL_HINT = "pip install 'mjx_maml[warp]'"


def check(impl: object, allow_auto: bool = True) -> str:
    """Returns `impl` if it is one of `CHOICES` (of `IMPLS` without `allow_auto`).

    Raises:
      ValueError: naming the value and the allowed ones (checked before anything is built or compiled).
    """
    allowed = CHOICES if allow_auto else IMPLS
    if not isinstance(impl, str) or impl not in allowed:
        raise ValueError(f"impl must be one of {', '.join(map(repr, allowed))}; got {impl!r}")
    return impl


def warp_installed() -> bool:
    """Whether warp-lang (the kernels of MuJoCo Warp) can be imported, as mujoco-mjx needs it.

    mujoco-mjx imports warp when it is itself imported and records the outcome; this reads that
    record where mujoco.mjx is importable, and otherwise whether a `warp` module is found at all.
    """
    if importlib.util.find_spec("warp") is None:
        return False
    try:
        from mujoco.mjx import warp as mjx_warp
    except ImportError:
        return False
    return bool(mjx_warp.WARP_INSTALLED)


def require_warp() -> None:
    """Raises an ImportError naming the install command if impl="warp" cannot run here."""
    if not warp_installed():
        raise ImportError(
            f"impl='warp' needs warp-lang (MuJoCo Warp's kernels), which is not installed: {INSTALL_HINT} "
            "(or use impl='jax')"
        )


def resolve(impl: str) -> str:
    """The implementation `impl` stands for: "auto" -> "warp" if JAX's default backend is a GPU and
    warp-lang is installed, else "jax"; "jax" and "warp" as they are (after `check`).

    Resolving "auto" asks JAX for its default backend, which starts JAX's backends: set the process
    settings first (`envs.runtime.configure`).
    """
    check(impl)
    if impl != "auto":
        return impl
    import jax

    return "warp" if jax.default_backend() == "gpu" and warp_installed() else "jax"
