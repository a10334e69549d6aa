"""Task sets by name: Meta-World's benchmarks (ML1, MT1, ML10, MT10, ML25, MT25, ML45, MT50, PAPER) and any
registered set.

`get(name, seed)` builds a task set; `register_task_set(name, factory)` adds one (an exact name such as
"test:pointmass", or a pattern such as "ML1:<task>" covering every "ML1:..." name), and `describe()`
lists them. A task set provides `TaskSetLike`: its train/test families, their task variants, jittable
meta-batch sampling and `make_env(families, group_size)`, the batch env that steps them.

Meta-World builds a benchmark's tasks on the host with NumPy's legacy global RNG (docs/metaworld.md §3.2):
seed it, then for each env, in benchmark order, call `reset()` 50 times and keep each `_last_rand_vec`.
Every `reset()` runs `reset_model()` twice, and each run draws one vector plus any rejection redraws,
keeping the last. `meta_world_rand_vecs` replays exactly those draws, so the same seed gives the same
task vectors as Meta-World (for any registered family: its own ranges); `TaskSet.sample` then draws
meta-batches from them inside `jit`.
"""

from __future__ import annotations

import dataclasses
import functools
import re
from collections.abc import Callable, Sequence
from typing import Any, Protocol, runtime_checkable

import jax
import jax.numpy as jnp
import numpy as np

from envs import impls, layout, registry
from envs.core import BatchEnv, Task
from envs.union import UnionVectorEnv
from envs.vector import VectorEnv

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
# Meta-World 3.1.1's larger benchmarks (metaworld.env_dict ML25_V3, MT25_V3, ML45_V3, MT50_V3), in its
# order. ML25's test split repeats basketball-v3 from its train split, as Meta-World's does.
MT25 = (
    "reach-v3", "push-v3", "pick-place-v3", "door-open-v3", "drawer-open-v3", "drawer-close-v3",
    "button-press-topdown-v3", "peg-insert-side-v3", "window-open-v3", "window-close-v3", "coffee-pull-v3",
    "pick-out-of-hole-v3", "disassemble-v3", "pick-place-wall-v3", "basketball-v3", "stick-pull-v3",
    "button-press-wall-v3", "faucet-open-v3", "door-lock-v3", "lever-pull-v3", "sweep-into-v3",
    "faucet-close-v3", "coffee-button-v3", "button-press-topdown-wall-v3", "dial-turn-v3",
)
ML25_TRAIN = MT25
ML25_TEST = ("basketball-v3", "door-close-v3", "shelf-place-v3", "sweep-v3", "button-press-v3")
ML45_TRAIN = (
    "assembly-v3", "basketball-v3", "button-press-topdown-v3", "button-press-topdown-wall-v3", "button-press-v3",
    "button-press-wall-v3", "coffee-button-v3", "coffee-pull-v3", "coffee-push-v3", "dial-turn-v3",
    "disassemble-v3", "door-close-v3", "door-open-v3", "drawer-close-v3", "drawer-open-v3", "faucet-open-v3",
    "faucet-close-v3", "hammer-v3", "handle-press-side-v3", "handle-press-v3", "handle-pull-side-v3",
    "handle-pull-v3", "lever-pull-v3", "pick-place-wall-v3", "pick-out-of-hole-v3", "push-back-v3",
    "pick-place-v3", "plate-slide-v3", "plate-slide-side-v3", "plate-slide-back-v3", "plate-slide-back-side-v3",
    "peg-insert-side-v3", "peg-unplug-side-v3", "soccer-v3", "stick-push-v3", "stick-pull-v3", "push-wall-v3",
    "push-v3", "reach-wall-v3", "reach-v3", "shelf-place-v3", "sweep-into-v3", "sweep-v3", "window-open-v3",
    "window-close-v3",
)
ML45_TEST = ("bin-picking-v3", "box-close-v3", "hand-insert-v3", "door-lock-v3", "door-unlock-v3")
MT50 = (
    "assembly-v3", "basketball-v3", "bin-picking-v3", "box-close-v3", "button-press-topdown-v3",
    "button-press-topdown-wall-v3", "button-press-v3", "button-press-wall-v3", "coffee-button-v3",
    "coffee-pull-v3", "coffee-push-v3", "dial-turn-v3", "disassemble-v3", "door-close-v3", "door-lock-v3",
    "door-open-v3", "door-unlock-v3", "hand-insert-v3", "drawer-close-v3", "drawer-open-v3", "faucet-open-v3",
    "faucet-close-v3", "hammer-v3", "handle-press-side-v3", "handle-press-v3", "handle-pull-side-v3",
    "handle-pull-v3", "lever-pull-v3", "pick-place-wall-v3", "pick-out-of-hole-v3", "pick-place-v3",
    "plate-slide-v3", "plate-slide-side-v3", "plate-slide-back-v3", "plate-slide-back-side-v3",
    "peg-insert-side-v3", "peg-unplug-side-v3", "soccer-v3", "stick-push-v3", "stick-pull-v3", "push-v3",
    "push-wall-v3", "push-back-v3", "reach-v3", "reach-wall-v3", "shelf-place-v3", "sweep-into-v3", "sweep-v3",
    "window-open-v3", "window-close-v3",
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


@runtime_checkable
class TaskSetLike(Protocol):
    """What a task set provides to a trainer (`TaskSet`, or any object a registered factory returns).

    Attributes:
      train_families, test_families: family names, in the order of the task batches' families.
      train_tasks, test_tasks: the variants of each family, family-major (`envs.layout`).
    """

    train_families: tuple[str, ...]
    test_families: tuple[str, ...]
    train_tasks: Any
    test_tasks: Any

    def sample(self, rng: jax.Array, split: str, tasks_per_family: int) -> Any:
        """`tasks_per_family` variants of every family of `split` ("train" or "test"), family-major; jittable."""
        ...

    def make_env(self, family_names: Sequence[str], group_size: int) -> BatchEnv:
        """The batch env of `group_size` consecutive envs per family of `family_names`."""
        ...


@dataclasses.dataclass(frozen=True)
class TaskSet:
    """A benchmark: train/test families and their task variants (family-major Task batches).

    Attributes:
      name: e.g. "ML1:push-v3".
      train_families, test_families: family names in benchmark order.
      train_tasks, test_tasks: Task batches of the same number of variants per family (N_GOALS = 50
        for Meta-World's sets), family-major.
      make_env: `(family_names, group_size) -> BatchEnv` stepping these tasks (default `envs.VectorEnv`).
    """

    name: str
    train_families: tuple[str, ...]
    test_families: tuple[str, ...]
    train_tasks: Task
    test_tasks: Task
    make_env: Callable[[Sequence[str], int], BatchEnv] = VectorEnv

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
        pool = self.variants_per_family(split)
        if not 1 <= tasks_per_family <= pool:
            raise ValueError(f"tasks_per_family must be in [1, {pool}] (the variants per family of {self.name}'s "
                             f"{split} split); got {tasks_per_family}")
        keys = jax.random.split(rng, len(families))
        index = jnp.stack([jax.random.choice(key, pool, (tasks_per_family,), replace=False) for key in keys])
        return layout.pick_variants(self.tasks(split), len(families), index)

    def variants_per_family(self, split: str) -> int:
        """Task variants of each family of `split` (N_GOALS = 50 for Meta-World's sets)."""
        return jax.tree.leaves(self.tasks(split))[0].shape[0] // len(self.families(split))


def task_batch(vecs: dict[str, np.ndarray], goal_observable: bool) -> Task:
    """The family-major Task batch of {family: (K_f, 6) Meta-World rand_vecs}, in the dict's order."""
    return layout.concat_families([registry.make_tasks(name, v, goal_observable) for name, v in vecs.items()])


def ml1(name: str, seed: int = 0) -> TaskSet:
    """ML1: one family, 50 train goals (seed) and 50 test goals (seed + 1), goal hidden."""
    registry.check_name(name)
    train = meta_world_rand_vecs([name], seed)
    test = meta_world_rand_vecs([name], seed + 1)
    return TaskSet(f"ML1:{name}", (name,), (name,), task_batch(train, False), task_batch(test, False))


def mt1(name: str, seed: int = 0) -> TaskSet:
    """MT1: one family, 50 goals, goal observable (no test split: the train tasks are reused)."""
    registry.check_name(name)
    tasks = task_batch(meta_world_rand_vecs([name], seed), True)
    return TaskSet(f"MT1:{name}", (name,), (name,), tasks, tasks)


def _multi(
    label: str, train: Sequence[str], test: Sequence[str], seed: int, test_seed: int, goal_observable: bool
) -> TaskSet:
    missing = [n for n in (*train, *test) if n not in registry.task_names()]
    if missing:
        raise ValueError(f"task set {label!r} needs task families not implemented yet: {', '.join(missing)}")
    train_vecs = meta_world_rand_vecs(train, seed)
    test_vecs = meta_world_rand_vecs(test, test_seed) if test else train_vecs
    return TaskSet(
        label, tuple(train), tuple(test) or tuple(train),
        task_batch(train_vecs, goal_observable), task_batch(test_vecs, goal_observable),
    )


# ML10 seeds both splits alike, as Meta-World does (its families are disjoint); PAPER's test families
# include two train families, whose test goals must be new, so its test split uses seed + 1 as ML1 does.
def ml10(seed: int = 0) -> TaskSet:
    """ML10: meta-train on 10 families, meta-test on 5 others, 50 goals each, goal hidden."""
    return _multi("ML10", ML10_TRAIN, ML10_TEST, seed, seed, False)


def mt10(seed: int = 0) -> TaskSet:
    """MT10: 10 families, 50 goals each, goal observable (the train tasks serve as the test split)."""
    return _multi("MT10", MT10, (), seed, seed, True)


def ml25(seed: int = 0) -> TaskSet:
    """ML25: meta-train on 25 families, meta-test on 5 (basketball among them, as in Meta-World), goal hidden."""
    return _multi("ML25", ML25_TRAIN, ML25_TEST, seed, seed, False)


def mt25(seed: int = 0) -> TaskSet:
    """MT25: 25 families, 50 goals each, goal observable (the train tasks serve as the test split)."""
    return _multi("MT25", MT25, (), seed, seed, True)


def ml45(seed: int = 0) -> TaskSet:
    """ML45: meta-train on 45 families, meta-test on 5 others, 50 goals each, goal hidden."""
    return _multi("ML45", ML45_TRAIN, ML45_TEST, seed, seed, False)


def mt50(seed: int = 0) -> TaskSet:
    """MT50: all 50 families, 50 goals each, goal observable (the train tasks serve as the test split)."""
    return _multi("MT50", MT50, (), seed, seed, True)


def paper(seed: int = 0) -> TaskSet:
    """PAPER: meta-train on 10 families; meta-test on push, handle-pull (new goals), drawer-close, sweep-into."""
    return _multi("PAPER", PAPER_TRAIN, PAPER_TEST, seed, seed + 1, False)


# ----------------------------------------------------------------------------- the task-set registry
@dataclasses.dataclass(frozen=True)
class _Registered:
    factory: Callable[..., TaskSetLike]  # factory(seed), or factory(arg, seed) for a pattern
    description: str
    pattern: bool


_TASK_SETS: dict[str, _Registered] = {}
_PATTERN = re.compile(r"^([^\s:<>]+):<([A-Za-z_]+)>$")  # "PREFIX:<arg>"
_NAME = re.compile(r"^[^\s<>]+$")


def _pattern_of(name: str) -> str | None:
    """The registered pattern "PREFIX:<arg>" that covers `name` ("PREFIX:something"), if any."""
    prefix, colon, arg = name.partition(":")
    if not (colon and arg):
        return None
    return next((key for key, entry in _TASK_SETS.items() if entry.pattern and key.partition(":")[0] == prefix), None)


def register_task_set(name: str, factory: Callable[..., TaskSetLike], description: str | None = None) -> None:
    """Makes `get(name, seed)` build a task set with `factory`.

    Args:
      name: an exact name ("PAPER", "test:pointmass"), built by `factory(seed)`; or a pattern
        "PREFIX:<arg>" ("ML1:<task>"), which covers every name "PREFIX:<something>", built by
        `factory(something, seed)`.
      factory: returns a `TaskSetLike` (e.g. a `TaskSet`; any object with its families, tasks,
        `sample` and `make_env`).
      description: one line for `describe()` (default: the first line of the factory's docstring).

    Raises:
      ValueError: if `name` is malformed, already registered, or an exact name a registered pattern
        covers (or a pattern covering a registered name), or `factory` is not callable.
    """
    pattern = isinstance(name, str) and _PATTERN.match(name) is not None
    if not isinstance(name, str) or not (pattern or _NAME.match(name)):
        raise ValueError(f"task set name must be a name without spaces or a pattern 'PREFIX:<arg>'; got {name!r}")
    if not callable(factory):
        raise ValueError(f"the factory of task set {name!r} must be callable; got {factory!r}")
    if name in _TASK_SETS:
        raise ValueError(f"task set {name!r} is already registered")
    prefix = name.partition(":")[0]
    clash = _pattern_of(name) if not pattern else next(
        (key for key in _TASK_SETS if key.partition(":")[0] == prefix and key.partition(":")[2]), None
    )
    if clash:
        raise ValueError(f"task set {name!r} overlaps the registered {clash!r}")
    if description is None:
        description = ((factory.__doc__ or "").strip().splitlines() or [""])[0]
    _TASK_SETS[name] = _Registered(factory, description, pattern)


def describe() -> list[tuple[str, str]]:
    """(name or pattern, one-line description) of every registered task set, in registration order."""
    return [(name, entry.description) for name, entry in _TASK_SETS.items()]


# How a batch env steps several families: one physics call per family (`envs.VectorEnv`), one per
# union scene of families that share a friction cone and table (`envs.union.UnionVectorEnv`), or one
# per table with every family on the elliptic cone (`UnionVectorEnv(cone="elliptic")`); the unions are
# a GPU design (benchmarks/RESULTS.md §7). "auto" is "union" for several families under "warp" and
# "per-family" otherwise (`resolve_mixed_step`).
MIXED_STEPS: tuple[str, ...] = ("per-family", "union", "union-elliptic", "auto")
# The `UnionVectorEnv` cone of each union step (None: each union keeps its families' own cone).
UNION_STEP_CONES: dict[str, str | None] = {"union": None, "union-elliptic": "elliptic"}


def check_mixed_step(mixed_step: str) -> None:
    """Raises ValueError naming `mixed_step` and `MIXED_STEPS` if it is not one of them."""
    if mixed_step not in MIXED_STEPS:
        raise ValueError(f"mixed_step must be one of {', '.join(map(repr, MIXED_STEPS))}; got {mixed_step!r}")


def resolve_mixed_step(mixed_step: str, impl: str, n_families: int) -> str:
    """`mixed_step` with "auto" resolved for batches of up to `n_families` families on the resolved
    physics `impl` ("jax" or "warp"): "union" under "warp" for more than one family (the ML10-size
    meta-iteration on one GPU: 8.2-8.6 s against 26.7 s family by family, benchmarks/RESULTS.md §7),
    else "per-family" (on the CPU's jax impl a union step costs 2.5x a family's per env). Other values
    are returned as they are (checked by `check_mixed_step`)."""
    check_mixed_step(mixed_step)
    if mixed_step != "auto":
        return mixed_step
    return "union" if impl == "warp" and n_families > 1 else "per-family"


def batch_env_factory(impl: str, mixed_step: str = "per-family") -> functools.partial:
    """`(family_names, group_size) -> batch env` on physics `impl` stepping several families as
    `mixed_step` says: `VectorEnv` ("per-family") or `UnionVectorEnv` with the step's cone.

    Raises:
      ValueError: for a bad `mixed_step`.
    """
    check_mixed_step(mixed_step)
    if mixed_step == "auto":
        raise ValueError(f"batch_env_factory needs a resolved mixed_step (resolve_mixed_step); got {mixed_step!r}")
    if mixed_step == "per-family":
        return functools.partial(VectorEnv, impl=impl)
    return functools.partial(UnionVectorEnv, impl=impl, cone=UNION_STEP_CONES[mixed_step])


def with_impl(task_set: TaskSetLike, impl: str, mixed_step: str = "per-family") -> TaskSetLike:
    """`task_set` whose batch envs run on physics implementation `impl` (envs/impls.py), stepping several
    families one physics call per family ("per-family": `envs.VectorEnv`), per union scene ("union":
    `envs.union.UnionVectorEnv`) or per union on the elliptic cone ("union-elliptic"; `MIXED_STEPS`);
    "auto" is "union" under "warp" where the set has several train or test families, else "per-family"
    (`resolve_mixed_step`).

    A `TaskSet` stepping `envs.VectorEnv`s gets `make_env = VectorEnv(..., impl=impl)` or
    `UnionVectorEnv(..., impl=impl)` ("auto" resolved; "jax" and "per-family" leave it as it is). A task
    set with envs of its own (another `make_env`) is left as it is for "jax" and "auto" (which then means
    its own envs) with "per-family".

    Raises:
      ValueError: for a bad `impl` or `mixed_step`, or "warp" or "union" for a task set whose envs are not
        `envs.VectorEnv`s.
    """
    impls.check(impl)
    check_mixed_step(mixed_step)
    own_envs = not (isinstance(task_set, TaskSet) and task_set.make_env is VectorEnv)
    name = getattr(task_set, "name", type(task_set).__name__)
    if impl == "warp" and own_envs:
        raise ValueError(f"impl='warp' is for the MJX task families' envs.VectorEnv; task set {name!r} builds envs of its own")
    if mixed_step not in ("per-family", "auto") and own_envs:
        raise ValueError(f"mixed_step={mixed_step!r} is for the MJX task families' envs.VectorEnv; task set {name!r} builds envs of its own")
    resolved = impls.resolve(impl)
    n_families = max(len(task_set.train_families), len(task_set.test_families))
    mixed_step = "per-family" if own_envs else resolve_mixed_step(mixed_step, resolved, n_families)
    if own_envs or (resolved == "jax" and mixed_step == "per-family"):
        return task_set
    if resolved == "warp":
        impls.require_warp()
    return dataclasses.replace(task_set, make_env=batch_env_factory(resolved, mixed_step))


def impl_of(task_set: TaskSetLike) -> str:
    """The physics implementation of the batch envs `task_set.make_env` builds: "warp" for a task set
    of `with_impl(..., "warp")`, "jax" otherwise (also for task sets with envs of their own)."""
    make_env = getattr(task_set, "make_env", None)
    return make_env.keywords.get("impl", "jax") if isinstance(make_env, functools.partial) else "jax"


def mixed_step_of(task_set: TaskSetLike) -> str:
    """How `task_set`'s batch envs step several families (`MIXED_STEPS`): "union" or "union-elliptic"
    for a task set of `with_impl(..., mixed_step=...)`, "per-family" otherwise."""
    make_env = getattr(task_set, "make_env", None)
    if not (isinstance(make_env, functools.partial) and make_env.func is UnionVectorEnv):
        return "per-family"
    return next(step for step, cone in UNION_STEP_CONES.items() if cone == make_env.keywords.get("cone"))


def get(name: str, seed: int = 0, impl: str = "jax", mixed_step: str = "per-family") -> TaskSetLike:
    """The task set registered as `name` (or covered by a registered pattern), built with `seed`.

    Built in: "ML1:<task>", "MT1:<task>" (<task> any registered family), "ML10", "MT10", "PAPER", "ML25",
    "MT25", "ML45", "MT50".
    `impl`: the physics of its batch envs, "jax", "warp" or "auto" (`with_impl`; envs/impls.py);
    `mixed_step`: how they step several families, one of `MIXED_STEPS` ("auto" resolved: `with_impl`).

    Raises:
      ValueError: naming the allowed names for an unknown set, the known families for an unknown
        <task>, and the missing families for a set whose families are not all implemented yet; a bad
        `impl` or `mixed_step` (before the set is built).
      TypeError: if the registered factory returns no `TaskSetLike`.
      ImportError: impl="warp" where warp-lang is missing (naming `pip install 'mjx_maml[warp]'`).
    """
    impls.check(impl)
    check_mixed_step(mixed_step)
    if name in _TASK_SETS:
        entry, args = _TASK_SETS[name], (seed,)
    elif (pattern := _pattern_of(name)) is not None:
        entry, args = _TASK_SETS[pattern], (name.partition(":")[2], seed)
    else:
        raise ValueError(
            f"unknown task set {name!r}; allowed: {', '.join(repr(n) for n in _TASK_SETS)} "
            f"(<task> in {', '.join(registry.task_names())})"
        )
    task_set = entry.factory(*args)
    if not isinstance(task_set, TaskSetLike):
        raise TypeError(f"the factory of task set {name!r} returned {type(task_set).__name__}, not a task set (TaskSetLike)")
    return with_impl(task_set, impl, mixed_step)


register_task_set("ML1:<task>", ml1)
register_task_set("MT1:<task>", mt1)
register_task_set("ML10", ml10)
register_task_set("MT10", mt10)
register_task_set("PAPER", paper)
register_task_set("ML25", ml25)
register_task_set("MT25", mt25)
register_task_set("ML45", ml45)
register_task_set("MT50", mt50)
