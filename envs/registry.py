"""Task-family registry: registration, names, construction, and batched task sampling.

Every task family is a `SawyerEnv` subclass registered with `register` (a class decorator): the built-in
Meta-World families register themselves when `envs` imports `envs.tasks`; a task outside the package
registers the same way from its own module (examples/battery_removal.py). A family's index in
`task_names()` (registration order) is its `Task.family`.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import TypeVar

import jax
import jax.numpy as jnp
import numpy as np

from envs import impls, layout, runtime
from envs.core import RAND_VEC_SIZE, Task
from envs.sawyer import SawyerEnv

_FAMILIES: dict[str, type[SawyerEnv]] = {}
_TASK_METHODS = ("scene_spec", "layout", "object_pose", "reward")  # what every task must define
E = TypeVar("E", bound=type[SawyerEnv])


def _check_bounds(cls: type, low_name: str, high_name: str, lengths: range) -> None:
    """`cls.<low_name>` and `cls.<high_name>`: equal-length finite sequences, length in `lengths`, low <= high."""
    try:
        low = np.asarray(getattr(cls, low_name), np.float64)
        high = np.asarray(getattr(cls, high_name), np.float64)
    except AttributeError as err:
        raise ValueError(f"task class {cls.__qualname__} must set {low_name} and {high_name}") from err
    except (TypeError, ValueError) as err:
        raise ValueError(f"task class {cls.__qualname__}: {low_name} and {high_name} must be sequences of numbers ({err})") from err
    allowed = f"{lengths.start}" if len(lengths) == 1 else f"{lengths.start} to {lengths.stop - 1}"
    if low.ndim != 1 or low.shape != high.shape or len(low) not in lengths:
        raise ValueError(
            f"task class {cls.__qualname__}: {low_name} and {high_name} must have the same length, {allowed}; "
            f"got {low.shape} and {high.shape}"
        )
    if not (np.isfinite(low).all() and np.isfinite(high).all() and (low <= high).all()):
        raise ValueError(f"task class {cls.__qualname__}: need finite {low_name} <= {high_name}; got {tuple(low.tolist())} and {tuple(high.tolist())}")


def register(cls: E) -> E:
    """Registers a task family under `cls.name`; returns `cls`, so it serves as a class decorator.

        @envs.register
        class BatteryRemovalV0(envs.sawyer.SawyerEnv):
            name = "battery-removal-v0"
            ...

    Registration only validates the class (no model is built until `envs.make(name)`).

    Raises:
      ValueError: naming the problem, if `cls` is not a SawyerEnv subclass, has no `name`, leaves one of
        scene_spec / layout / object_pose / reward undefined, has task-vector bounds (rand_low,
        rand_high) of unequal length or longer than 6, goal bounds (goal_low, goal_high) not of length 3,
        bounds with low > high, or if a family of that name is registered already.
    """
    if not (isinstance(cls, type) and issubclass(cls, SawyerEnv)):
        raise ValueError(f"envs.register takes a SawyerEnv subclass; got {cls!r}")
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not name or name != name.strip():
        raise ValueError(f"task class {cls.__qualname__} needs a `name` (a non-empty string without surrounding spaces); got {name!r}")
    missing = [m for m in _TASK_METHODS if getattr(cls, m) is getattr(SawyerEnv, m)]
    if missing:
        raise ValueError(f"task class {cls.__qualname__} ({name!r}) must define {', '.join(missing)}")
    _check_bounds(cls, "rand_low", "rand_high", range(1, RAND_VEC_SIZE + 1))
    _check_bounds(cls, "goal_low", "goal_high", range(3, 4))
    if name in _FAMILIES:
        other = _FAMILIES[name]
        raise ValueError(f"task family {name!r} is already registered (by {other.__module__}.{other.__qualname__})")
    _FAMILIES[name] = cls
    return cls


def task_names() -> tuple[str, ...]:
    """Every registered task family: the built-in Meta-World families first, then others in registration order."""
    return tuple(_FAMILIES)


def check_name(name: str) -> str:
    """Returns `name` if it is a registered task family, else raises a ValueError listing the known ones."""
    if name not in _FAMILIES:
        raise ValueError(f"unknown task {name!r}; known tasks: {', '.join(_FAMILIES)}")
    return name


def family_class(name: str) -> type[SawyerEnv]:
    """The env class of a task family (no model is built)."""
    return _FAMILIES[check_name(name)]


def make(name: str, impl: str = "jax") -> SawyerEnv:
    """The env of one task family on physics implementation `impl` (cached: one model per family and impl).

    Args:
      name: a registered family (`task_names()`).
      impl: "jax" (MJX's JAX physics), "warp" (MuJoCo Warp's kernels; needs warp-lang) or "auto"
        ("warp" on a GPU where warp-lang is installed, else "jax"); envs/impls.py.

    Warns once per process (`envs.runtime.warn_if_unconfigured`) when JAX runs on the CPU without the
    XLA flags `envs.runtime.configure()` sets.

    Raises:
      ValueError: for an unknown family or impl (before anything is built); ImportError: naming
        `pip install 'mjx_maml[warp]'` for impl="warp" where warp-lang is missing.
    """
    check_name(name)
    impls.check(impl)
    if impl == "warp":
        impls.require_warp()
    return _make(name, impls.resolve(impl))


@functools.lru_cache(maxsize=None)
def _make(name: str, impl: str) -> SawyerEnv:
    runtime.warn_if_unconfigured()
    return _FAMILIES[name](impl)


def family_index(name: str) -> int:
    """The family's `Task.family`: its index in `task_names()`."""
    return task_names().index(check_name(name))


def _rand_bounds(name: str) -> tuple[np.ndarray, np.ndarray]:
    cls = _FAMILIES[check_name(name)]
    return np.asarray(cls.rand_low, np.float32), np.asarray(cls.rand_high, np.float32)


def make_tasks(name: str, rand_vecs: np.ndarray | jax.Array, goal_observable: bool) -> Task:
    """A batch of tasks of one family from (n, k) task vectors (k = the family's vector length)."""
    low, _ = _rand_bounds(name)
    rand_vecs = jnp.asarray(rand_vecs, jnp.float32)
    if rand_vecs.ndim != 2 or rand_vecs.shape[1] != len(low):
        raise ValueError(f"{name} task vectors must have shape (n, {len(low)}); got {rand_vecs.shape}")
    n = rand_vecs.shape[0]
    padded = jnp.zeros((n, RAND_VEC_SIZE), jnp.float32).at[:, : len(low)].set(rand_vecs)
    return Task(
        family=jnp.full((n,), family_index(name), jnp.int32),
        rand_vec=padded,
        goal_observable=jnp.full((n,), goal_observable, bool),
    )


def _sample_family(rng: jax.Array, name: str, n: int) -> jax.Array:
    """(n, k) task vectors uniform in the family's ranges, redrawn as Meta-World's rejection loop does."""
    cls = _FAMILIES[name]
    low, high = _rand_bounds(name)

    def draw(key):
        def rejected(carry):
            _, vec = carry
            obj_xy, goal_xy = cls.object_goal_xy(vec)
            return jnp.linalg.norm(obj_xy - goal_xy) < cls.min_object_goal_xy

        def redraw(carry):
            key, _ = carry
            key, sub = jax.random.split(key)
            return key, jax.random.uniform(sub, low.shape, minval=low, maxval=high)

        first = redraw((key, jnp.zeros(low.shape)))
        if cls.min_object_goal_xy <= 0:
            return first[1]
        return jax.lax.while_loop(rejected, redraw, first)[1]

    return jax.vmap(draw)(jax.random.split(rng, n))


def sample_tasks(rng: jax.Array, names: str | Sequence[str], n_per_family: int, goal_observable: bool = False) -> Task:
    """Fresh task variants drawn from Meta-World's ranges: `n_per_family` of each family, family-major.

    Jittable (`names`, `n_per_family` and `goal_observable` static). Returns a Task batch of
    len(names) * n_per_family, laid out as `VectorEnv(names, n_per_family)` expects.
    """
    names = (names,) if isinstance(names, str) else tuple(names)
    if n_per_family < 1:
        raise ValueError(f"n_per_family must be >= 1; got {n_per_family}")
    keys = jax.random.split(rng, len(names))
    batches = [make_tasks(name, _sample_family(key, check_name(name), n_per_family), goal_observable) for key, name in zip(keys, names)]
    return layout.concat_families(batches)
