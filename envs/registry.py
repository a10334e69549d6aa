"""Task-family registry: names, construction, and batched task sampling."""

from __future__ import annotations

import functools
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from envs.sawyer import SawyerEnv
from envs import layout
from envs.core import RAND_VEC_SIZE, Task
from envs.tasks.basketball import BasketballV3
from envs.tasks.button_press import ButtonPressV3
from envs.tasks.button_press_topdown import ButtonPressTopdownV3
from envs.tasks.coffee_push import CoffeePushV3
from envs.tasks.door_close import DoorCloseV3
from envs.tasks.door_open import DoorOpenV3
from envs.tasks.drawer_close import DrawerCloseV3
from envs.tasks.drawer_open import DrawerOpenV3
from envs.tasks.handle_pull import HandlePullV3
from envs.tasks.lever_pull import LeverPullV3
from envs.tasks.peg_insert_side import PegInsertSideV3
from envs.tasks.pick_place import PickPlaceV3
from envs.tasks.push import PushV3
from envs.tasks.reach import ReachV3
from envs.tasks.shelf_place import ShelfPlaceV3
from envs.tasks.sweep import SweepV3
from envs.tasks.sweep_into import SweepIntoV3
from envs.tasks.window_open import WindowOpenV3

_FAMILIES: dict[str, type[SawyerEnv]] = {
    cls.name: cls for cls in (
        ReachV3, PushV3, SweepIntoV3, HandlePullV3, DrawerCloseV3,
        PickPlaceV3, DoorOpenV3, DrawerOpenV3, ButtonPressV3, WindowOpenV3,
        SweepV3, CoffeePushV3, ButtonPressTopdownV3, LeverPullV3,
        DoorCloseV3, PegInsertSideV3, BasketballV3, ShelfPlaceV3,
    )
}
TASK_NAMES: tuple[str, ...] = tuple(_FAMILIES)


def check_name(name: str) -> str:
    """Returns `name` if it is a known task family, else raises a ValueError listing the known ones."""
    if name not in _FAMILIES:
        raise ValueError(f"unknown task {name!r}; known tasks: {', '.join(TASK_NAMES)}")
    return name


def family_class(name: str) -> type[SawyerEnv]:
    """The env class of a task family (no model is built)."""
    return _FAMILIES[check_name(name)]


@functools.lru_cache(maxsize=None)
def make(name: str) -> SawyerEnv:
    """The env of one task family (cached: one compiled model per family)."""
    return _FAMILIES[check_name(name)]()


def family_index(name: str) -> int:
    return TASK_NAMES.index(check_name(name))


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
