"""The functional env API shared by every task: `Task`, `State`, the single-family `TaskEnv` protocol
and the `BatchEnv` protocol of a whole batch of envs.

Follows Brax / MuJoCo Playground: an env is a pair of pure functions

    state = env.reset(rng, task)        # rng: PRNGKey, task: Task (unbatched)
    state = env.step(state, action)     # action: (4,) float32 in [-1, 1]

that `jit` and `vmap`. A batch of tasks is one `Task` whose leaves carry a leading batch axis.
"""

from __future__ import annotations

from typing import Any, Protocol

import jax
import jax.numpy as jnp
from flax import struct

OBS_SIZE = 39
ACTION_SIZE = 4
RAND_VEC_SIZE = 6  # the longest Meta-World task vector; 3-entry vectors are zero padded
EPISODE_LENGTH = 500  # Meta-World's max_path_length: `truncation` is set on the 500th step


@struct.dataclass
class Task:
    """One Meta-World task variant, as arrays (a batch of tasks is the same tree with a leading axis).

    Attributes:
      family: () int32, index of the task family in `envs.task_names()` (registration order).
      rand_vec: (6,) float32, Meta-World's `_last_rand_vec` (object/goal positions, metres), zero padded.
      goal_observable: () bool, True shows the goal in obs[36:39] (MT benchmarks), False zeros it (ML).
    """

    family: jax.Array
    rand_vec: jax.Array
    goal_observable: jax.Array


@struct.dataclass
class State:
    """Environment state after a reset or a step.

    Attributes:
      data: the `mjx.Data` of the physics.
      obs: (39,) float32 observation, layout of Meta-World v3 (docs/metaworld.md §1.5).
      reward: () float32 in [0, 10], Meta-World reward v2 of the last step (0 after reset).
      done: () float32, 1.0 once the episode is truncated (Meta-World never terminates).
      metrics: per-step scalars for logging (`success`, `reward`).
      info: `success` () float32 (this step), `truncation` () float32, `steps` () int32,
        `prev_frame` (18,) the unclipped current frame kept for the next frame stack,
        `mocap_pos` (3,) the mocap target, `task` the Task, `episode` the per-episode constants.
    """

    data: Any
    obs: jax.Array
    reward: jax.Array
    done: jax.Array
    metrics: dict[str, jax.Array] = struct.field(default_factory=dict)
    info: dict[str, Any] = struct.field(default_factory=dict)


class TaskEnv(Protocol):
    """What every task family provides (see `envs.sawyer.SawyerEnv`)."""

    name: str
    observation_size: int
    action_size: int
    episode_length: int

    def reset(self, rng: jax.Array, task: Task) -> State: ...

    def step(self, state: State, action: jax.Array) -> State: ...


class BatchEnv(Protocol):
    """What a batch of envs provides to a trainer (`envs.VectorEnv`, or any env a task set makes).

    `reset(rng, tasks)` and `step(state, actions)` act on `batch_size` envs at once, laid out as
    `envs.layout` describes; the state exposes `obs` (batch_size, observation_size), `reward`
    (batch_size,), `done` (batch_size,) and `info["success"]` (batch_size,).
    """

    observation_size: int
    action_size: int
    episode_length: int
    batch_size: int

    def reset(self, rng: jax.Array, tasks: Any) -> Any: ...

    def step(self, state: Any, actions: jax.Array) -> Any: ...


def sanitize_action(action: jax.Array) -> jax.Array:
    """Checks the shape at trace time and makes the values safe.

    Args:
      action: (4,) array: dx, dy, dz in [-1, 1] (1 cm of mocap motion per unit) and gripper effort
        (+1 closes, -1 opens).

    Returns:
      (4,) float32 action with NaN replaced by 0 and every entry clipped to [-1, 1] (so +-inf become
      +-1). Meta-World clips the same way; only NaN handling is ours (Meta-World would propagate it).

    Raises:
      ValueError: if the action's shape is not (4,).
    """
    action = jnp.asarray(action)
    if action.shape != (ACTION_SIZE,):
        raise ValueError(
            f"action must have shape ({ACTION_SIZE},) (dx, dy, dz, grip) for one env; got {action.shape}. "
            "Batch envs with jax.vmap or envs.VectorEnv."
        )
    action = action.astype(jnp.float32)
    return jnp.clip(jnp.where(jnp.isnan(action), 0.0, action), -1.0, 1.0)
