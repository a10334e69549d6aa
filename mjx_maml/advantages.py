"""Advantages for one task's episodes: a per-task baseline (linear, as garage/ProMP, or a small
value network fitted from scratch) and GAE.

Every function acts on one task, shapes (E, T, ...) for E episodes of T steps; `vmap` batches tasks.
Episodes end at the horizon (Meta-World never terminates), so the value after the last step is 0,
as in garage and ProMP.
"""

from __future__ import annotations

from typing import Literal

import flax.linen as nn
import jax
import jax.numpy as jnp
import optax

Baseline = Literal["linear", "value"]
BASELINES: tuple[str, ...] = ("linear", "value")
VALUE_HIDDEN = (64, 64)  # tanh MLP of the "value" baseline
VALUE_FIT_STEPS = 100  # full-batch Adam steps per task and iteration
VALUE_FIT_LR = 1e-2


def discounted_cumsum(x: jax.Array, discount: float) -> jax.Array:
    """y_t = sum_{k >= t} discount^(k - t) x_k along the last axis (..., T)."""

    def back(carry, x_t):
        carry = x_t + discount * carry
        return carry, carry

    _, y = jax.lax.scan(back, jnp.zeros(x.shape[:-1], x.dtype), jnp.moveaxis(x, -1, 0), reverse=True)
    return jnp.moveaxis(y, 0, -1)


def linear_features(obs: jax.Array) -> jax.Array:
    """garage's LinearFeatureBaseline features of (E, T, O) observations -> (E, T, 2 O + 4).

    [clip(obs, -10, 10), its square, t/100, (t/100)^2, (t/100)^3, 1] with t the step index.
    """
    o = jnp.clip(obs, -10.0, 10.0)
    t = jnp.broadcast_to(jnp.arange(obs.shape[1], dtype=obs.dtype)[None, :, None] / 100.0, obs.shape[:2] + (1,))
    return jnp.concatenate([o, o**2, t, t**2, t**3, jnp.ones_like(t)], axis=-1)


def solve_spd(matrix: jax.Array, rhs: jax.Array) -> jax.Array:
    """Solves `matrix @ x = rhs` for a symmetric positive-definite (F, F) matrix, in plain XLA ops.

    A column-by-column Cholesky factorisation and two triangular sweeps (O(F^3), F = 82 here). It
    replaces `jnp.linalg.solve`, whose batched LAPACK kernel on CPU splits the batch over XLA's
    intra-op thread pool and waits on it from a pool thread: with the meta-batch split over host
    devices both devices' LU calls wait on each other's pool threads and the process deadlocks
    (measured on the 2-core CI machine with 2 host devices).
    Non-positive pivots give NaN, which the caller treats like LAPACK's singular-matrix failure.
    """
    n = matrix.shape[0]
    index = jnp.arange(n)

    def column(j, lower):
        row = lower[j]
        pivot = jnp.sqrt(matrix[j, j] - jnp.sum(jnp.where(index < j, row * row, 0.0)))
        below = (matrix[:, j] - jnp.sum(jnp.where(index[None, :] < j, lower * row[None, :], 0.0), axis=1)) / pivot
        new_column = jnp.where(index > j, below, jnp.where(index == j, pivot, 0.0))
        return lower.at[:, j].set(new_column)

    lower = jax.lax.fori_loop(0, n, column, jnp.zeros_like(matrix))

    def forward(i, y):
        return y.at[i].set((rhs[i] - jnp.sum(jnp.where(index < i, lower[i] * y, 0.0))) / lower[i, i])

    def backward(k, x):
        i = n - 1 - k
        return x.at[i].set((y[i] - jnp.sum(jnp.where(index > i, lower[:, i] * x, 0.0))) / lower[i, i])

    y = jax.lax.fori_loop(0, n, forward, jnp.zeros_like(rhs))
    return jax.lax.fori_loop(0, n, backward, jnp.zeros_like(rhs))


def fit_linear_baseline(features: jax.Array, returns: jax.Array, reg: float = 1e-5) -> jax.Array:
    """Ridge regression of returns on features, retried with 10x larger reg while it is not finite.

    Args:
      features: (M, F) one row per sample; returns: (M,) discounted return-to-go.
      reg: the first ridge coefficient; tries reg * 10^k for k = 0..4 (garage's schedule).

    Returns:
      (F,) weights of the first finite solution (zeros if none is).
    """
    gram = features.T @ features
    rhs = features.T @ returns
    regs = reg * 10.0 ** jnp.arange(5, dtype=features.dtype)
    solutions = jax.vmap(lambda r: solve_spd(gram + r * jnp.eye(gram.shape[0], dtype=gram.dtype), rhs))(regs)
    finite = jnp.all(jnp.isfinite(solutions), axis=1)
    return jnp.where(finite.any(), solutions[jnp.argmax(finite)], 0.0)


def fit_value_net(features: jax.Array, returns: jax.Array) -> jax.Array:
    """Fits a fresh tanh MLP (VALUE_HIDDEN) to standardised returns with VALUE_FIT_STEPS Adam steps.

    The net is initialised from the same fixed key every time, so the fit is a deterministic
    function of the task's data, like the linear baseline.

    Args:
      features: (M, F) `linear_features` rows; returns: (M,) discounted return-to-go.

    Returns:
      (M,) fitted values in return units.
    """
    net = nn.Sequential([layer for width in VALUE_HIDDEN for layer in (nn.Dense(width), jnp.tanh)] + [nn.Dense(1)])
    mean, std = returns.mean(), returns.std() + 1e-8
    target = (returns - mean) / std
    params = net.init(jax.random.PRNGKey(0), features[:1])
    optimizer = optax.adam(VALUE_FIT_LR)

    def step(carry, _):
        params, opt_state = carry
        grads = jax.grad(lambda p: jnp.mean((net.apply(p, features)[:, 0] - target) ** 2))(params)
        updates, opt_state = optimizer.update(grads, opt_state)
        return (optax.apply_updates(params, updates), opt_state), None

    (params, _), _ = jax.lax.scan(step, (params, optimizer.init(params)), None, length=VALUE_FIT_STEPS)
    return net.apply(params, features)[:, 0] * std + mean


def gae(reward: jax.Array, value: jax.Array, gamma: float, lam: float) -> jax.Array:
    """Generalised advantage estimate for (E, T) rewards and baseline values (value after T is 0)."""
    next_value = jnp.concatenate([value[:, 1:], jnp.zeros_like(value[:, :1])], axis=1)
    return discounted_cumsum(reward + gamma * next_value - value, gamma * lam)


def task_advantages(obs: jax.Array, reward: jax.Array, gamma: float, lam: float, baseline: Baseline) -> jax.Array:
    """Normalised GAE advantages of one task's episodes, with a baseline fitted on them.

    Args:
      obs: (E, T, O) observations; reward: (E, T) rewards.
      baseline: "linear" (ridge regression on `linear_features`) or "value" (`fit_value_net` on them).

    Returns:
      (E, T) advantages with zero mean and unit std over the task's E * T samples (ProMP's
      normalisation).
    """
    features = linear_features(obs).reshape(-1, 2 * obs.shape[-1] + 4)
    returns = discounted_cumsum(reward, gamma)
    if baseline == "linear":
        values = features @ fit_linear_baseline(features, returns.reshape(-1))
    else:
        values = fit_value_net(features, returns.reshape(-1))
    adv = gae(reward, values.reshape(reward.shape), gamma, lam)
    return (adv - adv.mean()) / (adv.std() + 1e-8)
