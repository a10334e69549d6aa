"""Per-task policy improvement measured step by step, on device: the core of evaluation.

`update_curve` runs U updates of N tasks' own params in one `lax.scan`. At every step u = 0..U-1 it
(1) plays one deterministic (mean-action) evaluation episode per task with the current params if u is
one of the requested evaluation steps (a `lax.cond`: other steps skip it, which keeps 500-update
baselines cheap), (2) rolls out E FRESH stochastic episodes per task with them, (3) fits advantages
on that data and (4) applies one update; after the last update it evaluates once more if U is
requested. Each update therefore sees only data of the params it improves, as in training's
`adapt_steps > 1`. The update rule is a parameter: the learner's inner step (`Adapter.update`) or a
from-scratch PPO step with Adam (`mjx_maml.baseline`). `curve_steps` is that scan over any run of
consecutive counts from a given (params, opt_state), so a long curve can go in chunks of one compiled
length (the evaluation's resumable PPO baseline); `curve_of` assembles their outputs.

One deterministic episode per task and step suffices: the resets of Meta-World's envs (and of the test
point mass) are deterministic given the task, so further mean-action episodes would repeat it.
"""

from __future__ import annotations

from typing import Any, Callable

import jax
import jax.numpy as jnp
from flax import struct

from envs import layout
from envs.core import BatchEnv
from mjx_maml.rollout import Trajectory, rollout
from mjx_maml.updates import Update

# (obs (E, T, O), reward (E, T), success (E, T)) -> adv (E, T), one task.
AdvantageFn = Callable[[jax.Array, jax.Array, jax.Array], jax.Array]


@struct.dataclass
class Curve:
    """Results of U updates of N tasks; eval row i is measured with the params after `eval_steps[i]` updates.

    Attributes:
      eval_steps: the S update counts evaluated, ascending (static).
      eval_return: (S, N) undiscounted return of the deterministic episode over the horizon.
      eval_success: (S, N) 1.0 if the episode succeeded at any step (Meta-World's success).
      eval_length: (S, N) int32 steps up to and including the first success (the horizon if none):
        the episode's length under Meta-World's evaluation-time terminate-on-success.
      eval_return_to_success: (S, N) return of those `eval_length` steps.
      data_return: (U, N) mean return of the E stochastic episodes that update u + 1 was fitted on.
      data_success: (U, N) their mean success.
    """

    eval_steps: tuple[int, ...] = struct.field(pytree_node=False)
    eval_return: jax.Array
    eval_success: jax.Array
    eval_length: jax.Array
    eval_return_to_success: jax.Array
    data_return: jax.Array
    data_success: jax.Array


def deterministic_summary(traj: Trajectory) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """(return, success, length, return_to_success), each (N,), of (N, 1, T) deterministic episodes."""
    reward, success = traj.reward[:, 0], traj.success[:, 0]
    horizon = reward.shape[-1]
    succeeded = success.max(-1)
    length = jnp.where(succeeded > 0, jnp.argmax(success > 0, axis=-1) + 1, horizon).astype(jnp.int32)
    until = jnp.arange(horizon)[None, :] < length[:, None]
    return reward.sum(-1), succeeded, length, jnp.where(until, reward, 0.0).sum(-1)


def update_keys(rng: jax.Array, n_updates: int) -> jax.Array:
    """(U + 1,) PRNGKeys: key u drives update u's rollouts (the last is unused: U + 1 scan steps)."""
    return jax.random.split(rng, n_updates + 1)


def fresh_update(
    env: BatchEnv,
    apply_fn: Callable,
    update: Update,
    advantage_fn: AdvantageFn,
    params: Any,
    opt_state: Any,
    env_tasks: Any,
    key: jax.Array,
    horizon: int,
) -> tuple[Any, Any, Trajectory]:
    """One update of every task's params on E fresh stochastic episodes of them.

    Args:
      env, apply_fn, update, advantage_fn, horizon: as for `update_curve`.
      params, opt_state: per-task params and optimiser state, leading axis N on every leaf.
      env_tasks: (N * E,) env tasks, each task repeated E times consecutively (`layout.repeat_episodes`).
      key: PRNGKey of this update's rollouts (split over the N tasks).

    Returns:
      (updated params, updated opt_state, the Trajectory (N, E, T, ...) the update was fitted on).
    """
    n_tasks = jax.tree.leaves(params)[0].shape[0]
    traj = rollout(env, apply_fn, params, env_tasks, jax.random.split(key, n_tasks), horizon)
    adv = jax.vmap(advantage_fn)(traj.obs, traj.reward, traj.success)
    params, opt_state = jax.vmap(update)(params, opt_state, traj, adv)
    return params, opt_state, traj


def adapt(
    env: BatchEnv,
    apply_fn: Callable,
    update: Update,
    advantage_fn: AdvantageFn,
    params: Any,
    opt_state: Any,
    tasks: Any,
    rng: jax.Array,
    n_updates: int,
    horizon: int,
) -> Any:
    """Every task's params after U = n_updates fresh-data updates: those `update_curve` measures at
    step U for the same arguments (same rollout keys, same updates). Arguments as for `update_curve`.

    Returns:
      The params after U updates, leading axis N on every leaf. Jittable with `n_updates` and
      `horizon` static.
    """
    env_tasks = layout.repeat_episodes(tasks, env.batch_size // jax.tree.leaves(params)[0].shape[0])

    def step(carry, key):
        p, o, _ = fresh_update(env, apply_fn, update, advantage_fn, *carry, env_tasks, key, horizon)
        return (p, o), None

    (params, _), _ = jax.lax.scan(step, (params, opt_state), update_keys(rng, n_updates)[:n_updates])
    return params


def check_eval_steps(n_updates: int, eval_steps: tuple[int, ...] | None) -> tuple[int, ...]:
    """`eval_steps` sorted without repeats (None: every count 0..U).

    Raises:
      ValueError: if an eval step is outside [0, U].
    """
    eval_steps = tuple(range(n_updates + 1)) if eval_steps is None else tuple(sorted(set(eval_steps)))
    if any(not 0 <= k <= n_updates for k in eval_steps):
        raise ValueError(f"eval_steps {eval_steps} must lie in [0, {n_updates}] (the number of updates)")
    return eval_steps


def curve_steps(
    env: BatchEnv,
    eval_env: BatchEnv,
    apply_fn: Callable,
    update: Update,
    advantage_fn: AdvantageFn,
    carry: tuple[Any, Any],
    tasks: Any,
    keys: jax.Array,
    counts: jax.Array,
    n_updates: int,
    horizon: int,
    eval_steps: tuple[int, ...],
    eval_horizon: int = 0,
) -> tuple[tuple[Any, Any], tuple[jax.Array, ...], tuple[jax.Array, jax.Array]]:
    """Steps `counts` of `update_curve`'s scan from `carry` = (params, opt_state): at count c the
    deterministic episode if c is in `eval_steps` (zeros otherwise), then update c + 1 on key c if
    c < U. A count past U does nothing, so a run of U + 1 steps can go in chunks of one length.

    Args:
      counts: (C,) int32 update counts, consecutive; keys: (C,) their PRNGKeys (`update_keys` rows).
      the rest: as `update_curve`.

    Returns:
      (the carry after the last count, the (C, N) deterministic-episode stats of each count as
      `Curve`'s eval fields, the (C, N) (data return, data success) of each count's update).
    """
    n_tasks = jax.tree.leaves(carry[0])[0].shape[0]
    episodes = env.batch_size // n_tasks
    env_tasks = layout.repeat_episodes(tasks, episodes)
    eval_keys = jax.random.split(jax.random.PRNGKey(0), n_tasks)  # unused by mean actions; reset key only

    def evaluate(p):
        return deterministic_summary(rollout(eval_env, apply_fn, p, tasks, eval_keys, eval_horizon or horizon,
                                             deterministic=True))

    def skip_eval(p):
        return jax.tree.map(lambda x: jnp.zeros(x.shape, x.dtype), jax.eval_shape(evaluate, p))

    def improve(p, o, key):
        """One fresh-data update, and the stats of its data."""
        p, o, traj = fresh_update(env, apply_fn, update, advantage_fn, p, o, env_tasks, key, horizon)
        return p, o, (traj.reward.sum(-1).mean(-1), traj.success.max(-1).mean(-1))

    def skip_update(p, o, key):
        return p, o, (jnp.zeros(n_tasks), jnp.zeros(n_tasks))

    def step(carry, inputs):
        (p, o), (key, do_eval, do_update) = carry, inputs
        measured = jax.lax.cond(do_eval, evaluate, skip_eval, p)
        p, o, data = jax.lax.cond(do_update, improve, skip_update, p, o, key)
        return (p, o), (measured, data)

    do_eval, do_update = jnp.isin(counts, jnp.asarray(eval_steps, jnp.int32)), counts < n_updates
    carry, (measured, data) = jax.lax.scan(step, carry, (keys, do_eval, do_update))
    return carry, measured, data


def curve_of(eval_steps: tuple[int, ...], n_updates: int, measured: tuple, data: tuple) -> Curve:
    """The Curve of `curve_steps`' outputs over counts 0..U (and any past U), in order."""
    rows = jnp.asarray(eval_steps, jnp.int32)
    return Curve(eval_steps, *(m[rows] for m in measured), *(d[:n_updates] for d in data))


def update_curve(
    env: BatchEnv,
    eval_env: BatchEnv,
    apply_fn: Callable,
    update: Update,
    advantage_fn: AdvantageFn,
    params: Any,
    opt_state: Any,
    tasks: Any,
    rng: jax.Array,
    n_updates: int,
    horizon: int,
    eval_steps: tuple[int, ...] | None = None,
    eval_horizon: int = 0,
) -> Curve:
    """U = n_updates fresh-data updates of every task's params, evaluated after `eval_steps` of them.

    Args:
      env: batch env of N * E envs (E episodes per task, consecutive) for the stochastic rollouts.
      eval_env: batch env of N envs (one deterministic episode per task).
      apply_fn: `(params, obs) -> (mean, log_std)` of the policy.
      update: one update of one task (vmapped over the N tasks here).
      advantage_fn: advantages of one task's episodes.
      params, opt_state: per-task initial params and optimiser state, leading axis N on every leaf.
      tasks: (N,) env tasks in the envs' (family-major) layout.
      rng: PRNGKey of the stochastic rollouts (one split per step and task).
      n_updates: U >= 0.
      horizon: env steps per episode.
      eval_steps: update counts in [0, U] after which to play the deterministic episode (default:
        every one, 0..U).
      eval_horizon: env steps of the deterministic episode (0: `horizon`); at most eval_env's
        episode_length.

    Returns:
      The Curve. Jittable with `n_updates`, `horizon`, `eval_steps` and `eval_horizon` static.

    Raises:
      ValueError: if an eval step is outside [0, U].
    """
    eval_steps = check_eval_steps(n_updates, eval_steps)
    # U + 1 scan steps (the last only evaluates), so each env's rollout is compiled once.
    _, measured, data = curve_steps(env, eval_env, apply_fn, update, advantage_fn, (params, opt_state), tasks,
                                    update_keys(rng, n_updates), jnp.arange(n_updates + 1), n_updates, horizon,
                                    eval_steps, eval_horizon)
    return curve_of(eval_steps, n_updates, measured, data)
