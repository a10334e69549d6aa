"""Batched on-device rollouts: one `jax.lax.scan` over the horizon, every task's episodes in parallel."""

from __future__ import annotations

from typing import Any, Callable

import jax
import jax.numpy as jnp
from flax import struct

from envs.core import BatchEnv
from mjx_maml.policy import gaussian_log_prob, sample_action


@struct.dataclass
class Trajectory:
    """Episodes grouped by task: N tasks x E episodes x T steps.

    Attributes:
      obs: (N, E, T, O) observation the action was taken in.
      action: (N, E, T, A) unclipped Gaussian sample (the env got `clip(action, -1, 1)`).
      logp: (N, E, T) log-prob of `action` under the sampling params (nats).
      reward: (N, E, T) reward of the step.
      success: (N, E, T) 1.0 where the step's `info["success"]` was set.
    """

    obs: jax.Array
    action: jax.Array
    logp: jax.Array
    reward: jax.Array
    success: jax.Array


def rollout(
    env: BatchEnv,
    apply_fn: Callable[[Any, jax.Array], tuple[jax.Array, jax.Array]],
    params: Any,
    tasks: Any,
    task_rngs: jax.Array,
    horizon: int,
    deterministic: bool = False,
) -> Trajectory:
    """Runs `horizon` steps of every env from a reset, each task with its own params and noise.

    Args:
      env: the batch env; `env.batch_size` must equal N * E.
      apply_fn: `(params, obs (E, O)) -> (mean (E, A), log_std (A,))` for one task's params.
      params: policy params with a leading task axis N on every leaf.
      tasks: env tasks (batch_size,), each task repeated E times consecutively (jnp.repeat).
      task_rngs: (N,) PRNGKeys, one per task: its action noise depends on nothing else, so a batch
        split over devices samples exactly what the whole batch would. The env's reset gets the
        first task's key (the Meta-World envs' reset is deterministic).
      horizon: steps per episode T.
      deterministic: take the mean action (no noise; `logp` is then the density at the mean), as
        evaluation episodes do.

    Returns:
      The Trajectory (N, E, T, ...).
    """
    return _rollout(env, apply_fn, params, tasks, task_rngs, horizon, deterministic, keep_states=False)[0]


def rollout_with_states(
    env: BatchEnv,
    apply_fn: Callable[[Any, jax.Array], tuple[jax.Array, jax.Array]],
    params: Any,
    tasks: Any,
    task_rngs: jax.Array,
    horizon: int,
    deterministic: bool = False,
) -> tuple[Trajectory, Any]:
    """`rollout`, also returning the env state at the reset and after every step (e.g. to render it).

    Returns:
      (the Trajectory (N, E, T, ...), the env states stacked on a leading axis of T + 1: row 0 the
      reset, row t the state after step t; each leaf (T + 1, *the env state's leaf shape)).
    """
    return _rollout(env, apply_fn, params, tasks, task_rngs, horizon, deterministic, keep_states=True)


def _rollout(env, apply_fn, params, tasks, task_rngs, horizon, deterministic, keep_states):
    """The one scan of `rollout` and `rollout_with_states`: (Trajectory, stacked states or None)."""
    n_tasks = jax.tree.leaves(params)[0].shape[0]
    episodes = env.batch_size // n_tasks
    first = env.reset(task_rngs[0], tasks)
    step_rngs = jnp.swapaxes(jax.vmap(lambda key: jax.random.split(key, horizon))(task_rngs), 0, 1)  # (T, N)

    def step(state, rngs):
        obs = state.obs.reshape(n_tasks, episodes, -1)
        mean, log_std = jax.vmap(apply_fn)(params, obs)
        if deterministic:
            action, logp = mean, gaussian_log_prob(mean, log_std[:, None, :], mean)
        else:
            action, logp = jax.vmap(sample_action)(rngs, mean, log_std[:, None, :])
        state = env.step(state, jnp.clip(action, -1.0, 1.0).reshape(env.batch_size, -1))
        reward = state.reward.reshape(n_tasks, episodes)
        success = state.info["success"].reshape(n_tasks, episodes)
        return state, (Trajectory(obs, action, logp, reward, success), state if keep_states else None)

    _, (traj, states) = jax.lax.scan(step, first, step_rngs)
    traj = jax.tree.map(lambda x: jnp.moveaxis(x, 0, 2), traj)
    if keep_states:
        states = jax.tree.map(lambda a, b: jnp.concatenate([a[None], b]), first, states)
    return traj, states


def episode_stats(traj: Trajectory) -> tuple[jax.Array, jax.Array]:
    """Per-episode undiscounted return and Meta-World success (success at any step).

    Returns:
      (return (N, E), success (N, E) in {0, 1}).
    """
    return traj.reward.sum(-1), traj.success.max(-1)
