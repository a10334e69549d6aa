"""Meta-World's benchmark task sets (ML1, MT1, ML10, MT10, PAPER) with its own seeded task vectors.

Meta-World builds a benchmark's tasks on the host with NumPy's legacy global RNG (docs/metaworld.md §3.2):
seed it, then for each env, in benchmark order, call `reset()` 50 times and keep each `_last_rand_vec`.
Every `reset()` runs `reset_model()` twice, and each run draws one vector plus any rejection redraws,
keeping the last. `meta_world_rand_vecs` replays exactly those draws, so the same seed gives the same
task vectors as Meta-World; `TaskSet.sample` then draws meta-batches from them inside `jit`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from envs import registry
from envs.core import Task

N_GOALS = 50  # task variants per env class in every Meta-World benchmark
RESET_MODEL_CALLS_PER_RESET = 2

ML10_TRAIN = (
    "reach-v3", "push-v3", "pick-place-v3", "door-open-v3", "drawer-close-v3",
    "button-press-topdown-v3", "peg-insert-side-v3", "window-open-v3", "sweep-v3", "basketball-v3",
)
ML10_TEST = ("drawer-open-v3", "door-close-v3", "shelf-place-v3", "sweep-into-v3", "lever-pull-v3")
MT10 = (
    "reach-v3", "push-v3", "pick-place-v3", "door-open-v3", "drawer-open-v3", "drawer-close-v3",
    "button-press-topdown-v3", "peg-insert-side-v3", "window-open-v3", "window-close-v3",
)
# The paper's setting: meta-train on 10 tasks, meta-test on seen (push, handle-pull: new goals) and unseen
# (drawer-close, sweep-into) families.
PAPER_TRAIN = (
    "push-v3", "handle-pull-v3", "reach-v3", "pick-place-v3", "sweep-v3",
    "drawer-open-v3", "button-press-v3", "door-open-v3", "window-open-v3", "coffee-push-v3",
)
PAPER_TEST = ("push-v3", "handle-pull-v3", "drawer-close-v3", "sweep-into-v3")


def _draw_reset_vector(name: str, rng: np.random.RandomState) -> np.ndarray:
    """The task vector one Meta-World `reset()` of `name` leaves in `_last_rand_vec`."""
    cls = registry.family_class(name)
    low, high = np.asarray(cls.rand_low), np.asarray(cls.rand_high)
    for _ in range(RESET_MODEL_CALLS_PER_RESET):
        vec = rng.uniform(low, high, size=low.size)
        while cls.min_object_goal_xy > 0 and np.linalg.norm(np.subtract(*cls.object_goal_xy(vec))) < cls.min_object_goal_xy:
            vec = rng.uniform(low, high, size=low.size)
    return vec


def meta_world_rand_vecs(names: Sequence[str], seed: int | None) -> dict[str, np.ndarray]:
    """Meta-World's `_make_tasks`: {name: (50, k) float64 task vectors} for envs built in this order.

    With a seed, NumPy's global RNG is seeded for the duration and restored afterwards, as Meta-World
    does; with None the current global state is used (and advanced).
    """
    saved = np.random.get_state() if seed is not None else None
    if seed is not None:
        np.random.seed(seed)
    rng = np.random.mtrand._rand  # the legacy global RandomState that np.random.uniform uses
    try:
        out = {name: np.stack([_draw_reset_vector(name, rng) for _ in range(N_GOALS)]) for name in names}
    finally:
        if saved is not None:
            np.random.set_state(saved)
    return out


@dataclasses.dataclass(frozen=True)
class TaskSet:
    """A benchmark: train/test families and their task variants (family-major Task batches).

    Attributes:
      name: e.g. "ML1:push-v3".
      train_families, test_families: family names in benchmark order.
      train_tasks, test_tasks: Task batches of N_GOALS tasks per family, family-major.
    """

    name: str
    train_families: tuple[str, ...]
    test_families: tuple[str, ...]
    train_tasks: Task
    test_tasks: Task

    def families(self, split: str) -> tuple[str, ...]:
        if split not in ("train", "test"):
            raise ValueError(f"split must be 'train' or 'test'; got {split!r}")
        return self.train_families if split == "train" else self.test_families

    def tasks(self, split: str) -> Task:
        self.families(split)
        return self.train_tasks if split == "train" else self.test_tasks

    def sample(self, rng: jax.Array, split: str, tasks_per_family: int) -> Task:
        """`tasks_per_family` distinct variants of every family of `split`, family-major; jittable.

        Meta-World's samplers draw a task per sub-env uniformly from the class's 50 tasks; here each
        family's variants are drawn without replacement (all 50 are used when tasks_per_family = 50).
        """
        families = self.families(split)
        if not 1 <= tasks_per_family <= N_GOALS:
            raise ValueError(f"tasks_per_family must be in [1, {N_GOALS}]; got {tasks_per_family}")
        keys = jax.random.split(rng, len(families))
        picks = [
            i * N_GOALS + jax.random.choice(key, N_GOALS, (tasks_per_family,), replace=False)
            for i, key in enumerate(keys)
        ]
        index = jnp.concatenate(picks)
        return jax.tree.map(lambda x: x[index], self.tasks(split))


def _task_batch(vecs: dict[str, np.ndarray], goal_observable: bool) -> Task:
    batches = [registry.make_tasks(name, v, goal_observable) for name, v in vecs.items()]
    return jax.tree.map(lambda *xs: jnp.concatenate(xs), *batches)


def ml1(name: str, seed: int = 0) -> TaskSet:
    """ML1: one family, 50 train goals (seed) and 50 test goals (seed + 1), goal hidden."""
    registry.check_name(name)
    train = meta_world_rand_vecs([name], seed)
    test = meta_world_rand_vecs([name], seed + 1)
    return TaskSet(f"ML1:{name}", (name,), (name,), _task_batch(train, False), _task_batch(test, False))


def mt1(name: str, seed: int = 0) -> TaskSet:
    """MT1: one family, 50 goals, goal observable (no test split: the train tasks are reused)."""
    registry.check_name(name)
    tasks = _task_batch(meta_world_rand_vecs([name], seed), True)
    return TaskSet(f"MT1:{name}", (name,), (name,), tasks, tasks)


def _multi(
    label: str, train: Sequence[str], test: Sequence[str], seed: int, test_seed: int, goal_observable: bool
) -> TaskSet:
    train_vecs = meta_world_rand_vecs(train, seed)
    test_vecs = meta_world_rand_vecs(test, test_seed) if test else train_vecs
    return TaskSet(
        label, tuple(train), tuple(test) or tuple(train),
        _task_batch(train_vecs, goal_observable), _task_batch(test_vecs, goal_observable),
    )


def get(name: str, seed: int = 0) -> TaskSet:
    """A task set by name: "ML1:<task>", "MT1:<task>", "ML10", "MT10", "PAPER".

    Raises a ValueError naming the allowed values for an unknown set, and one naming the missing
    task families for a set whose families are not all implemented yet.
    """
    kind, _, task = name.partition(":")
    if kind == "ML1" and task:
        return ml1(task, seed)
    if kind == "MT1" and task:
        return mt1(task, seed)
    # (train, test, test seed, goal observable). ML10 seeds both splits alike, as Meta-World does (its
    # families are disjoint); PAPER's test families include two train families, whose test goals must be
    # new, so its test split uses seed + 1 as ML1 does.
    multi = {
        "ML10": (ML10_TRAIN, ML10_TEST, seed, False),
        "MT10": (MT10, (), seed, True),
        "PAPER": (PAPER_TRAIN, PAPER_TEST, seed + 1, False),
    }
    if name in multi:
        train, test, test_seed, observable = multi[name]
        missing = [n for n in (*train, *test) if n not in registry.TASK_NAMES]
        if missing:
            raise ValueError(f"task set {name!r} needs task families not implemented yet: {', '.join(missing)}")
        return _multi(name, train, test, seed, test_seed, observable)
    raise ValueError(
        f"unknown task set {name!r}; allowed: 'ML1:<task>', 'MT1:<task>' (task in {', '.join(registry.TASK_NAMES)}), "
        f"{', '.join(multi)}"
    )
