"""A tiny pure-JAX stand-in for `envs.VectorEnv` / `envs.task_sets` (tests only): a task set that is not MJX.

A point "hand" starts at HAND_INIT and moves by MAX_SPEED * clip(action[:3]) per step towards a
hidden goal `rand_vec[3:6]`. Reward is 10 * a long-tail tolerance of the distance (1 within 5 cm,
0.1 at 30 cm beyond), success is distance < 5 cm. Observations are 39-d: hand position in [0:3],
the goal in [36:39] only when goal_observable, zeros elsewhere (Meta-World's layout).

Importing this module registers the task sets "test:pointmass" (one family) and "test:pointmass2" (two
families with different goal regions) with `envs.register_task_set`: `envs.task_sets.get(name, seed)`
then returns a `PointMassTaskSet`, whose `make_env` builds the `PointMassVectorEnv`.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

import envs
from envs import layout

OBS_SIZE, ACTION_SIZE, EPISODE_LENGTH = 39, 4, 500
HAND_INIT = (0.0, 0.6, 0.2)
MAX_SPEED = 0.02  # metres per step at |action| = 1
GOAL_LOW = {"reach": (-0.1, 0.8, 0.05), "reach-left": (-0.4, 0.5, 0.05)}
GOAL_HIGH = {"reach": (0.1, 0.9, 0.3), "reach-left": (-0.2, 0.7, 0.3)}
TASKS_PER_FAMILY = 50


@struct.dataclass
class Task:
    family: jax.Array  # () int32
    rand_vec: jax.Array  # (6,) float32, goal in [3:6]
    goal_observable: jax.Array  # () bool


@struct.dataclass
class State:
    data: jax.Array  # (3,) hand position
    obs: jax.Array
    reward: jax.Array
    done: jax.Array
    info: dict


def _reward(hand, goal):
    dist = jnp.linalg.norm(hand - goal, axis=-1)
    x = jnp.maximum(dist - 0.05, 0.0) / 0.3
    return 10.0 / (1.0 + 9.0 * x**2), (dist < 0.05).astype(jnp.float32)


def _obs(hand, task):
    goal = jnp.where(task.goal_observable[:, None], task.rand_vec[:, 3:6], 0.0)
    pad = jnp.zeros(hand.shape[:-1] + (OBS_SIZE - 6,), hand.dtype)
    return jnp.concatenate([hand, pad, goal], axis=-1)


@dataclasses.dataclass(frozen=True)
class PointMassVectorEnv:
    family_names: tuple[str, ...]
    group_size: int
    observation_size: int = OBS_SIZE
    action_size: int = ACTION_SIZE
    episode_length: int = EPISODE_LENGTH

    @property
    def batch_size(self) -> int:
        return len(self.family_names) * self.group_size

    def reset(self, rng, tasks: Task) -> State:
        del rng
        hand = jnp.broadcast_to(jnp.asarray(HAND_INIT, jnp.float32), (self.batch_size, 3))
        zeros = jnp.zeros((self.batch_size,), jnp.float32)
        info = {"success": zeros, "task": tasks, "steps": jnp.zeros((self.batch_size,), jnp.int32)}
        return State(hand, _obs(hand, tasks), zeros, zeros, info)

    def step(self, state: State, actions) -> State:
        assert actions.shape == (self.batch_size, ACTION_SIZE), actions.shape
        tasks = state.info["task"]
        hand = state.data + MAX_SPEED * jnp.clip(actions[:, :3], -1.0, 1.0)
        reward, success = _reward(hand, tasks.rand_vec[:, 3:6])
        steps = state.info["steps"] + 1
        done = (steps >= self.episode_length).astype(jnp.float32)
        info = {"success": success, "task": tasks, "steps": steps}
        return State(hand, _obs(hand, tasks), reward, done, info)


@dataclasses.dataclass(frozen=True)
class PointMassTaskSet:
    """Fixed pools of goals per family (like Meta-World's 50 variants), split train/test."""

    train_families: tuple[str, ...]
    test_families: tuple[str, ...]
    train_tasks: Task
    test_tasks: Task

    def sample(self, rng, split: str, tasks_per_family: int) -> Task:
        pool = {"train": self.train_tasks, "test": self.test_tasks}[split]
        n_families = pool.family.shape[0] // TASKS_PER_FAMILY
        idx = jax.random.randint(rng, (n_families, tasks_per_family), 0, TASKS_PER_FAMILY)
        return layout.pick_variants(pool, n_families, idx)

    def make_env(self, family_names, group_size: int) -> PointMassVectorEnv:
        return PointMassVectorEnv(tuple(family_names), group_size)


def make_tasks(families: tuple[str, ...], seed: int) -> Task:
    rng = np.random.default_rng(seed)
    goals = np.concatenate(
        [rng.uniform(GOAL_LOW[f], GOAL_HIGH[f], size=(TASKS_PER_FAMILY, 3)) for f in families]
    ).astype(np.float32)
    n = len(goals)
    rand_vec = np.concatenate([np.zeros((n, 3), np.float32), goals], axis=1)
    family = np.repeat(np.arange(len(families), dtype=np.int32), TASKS_PER_FAMILY)
    return Task(jnp.asarray(family), jnp.asarray(rand_vec), jnp.zeros((n,), bool))


def make_task_set(families: tuple[str, ...], seed: int) -> PointMassTaskSet:
    """Train goals drawn with `seed`, test goals with seed + 1."""
    return PointMassTaskSet(families, families, make_tasks(families, seed), make_tasks(families, seed + 1))


envs.register_task_set("test:pointmass", lambda seed: make_task_set(("reach",), seed), "tests: a point mass reaching 50 goals")
envs.register_task_set(
    "test:pointmass2", lambda seed: make_task_set(("reach", "reach-left"), seed), "tests: a point mass, two goal regions"
)
