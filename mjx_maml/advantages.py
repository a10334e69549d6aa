"""Advantages for one task's episodes: a per-task baseline and GAE, plus the baseline's diagnostics.

Every function acts on one task, shapes (E, T, ...) for E episodes of T steps; `vmap` batches tasks.
Episodes end at the horizon (Meta-World never terminates), so the value after the last step is 0,
as in garage and ProMP.

Baselines (`MAMLConfig.baseline`), each fitted to the discounted returns-to-go of the task's samples:
- "linear": garage/ProMP's LinearFeatureBaseline, exactly as published (features of
  `linear_features`, ridge 1e-5 grown 10x while the solve is not finite);
- "linear_std": the same features with every column standardised over the fitted samples and a ridge
  of `ridge` x the sample count (a well-conditioned solve in float32 even where t^3 reaches 125);
- "time": only the time features [t, t^2, t^3] (standardised, same ridge): a baseline that cannot
  overfit the state;
- "value": a small tanh MLP fitted from a fixed init (`fit_value_net`).
With `holdout`, each episode's values come from a fit on the task's other episodes (cross-fitting),
so an episode's advantages do not contain its own overfit. Fits take per-sample weights (0 or 1) for
that.
"""

from __future__ import annotations

import flax.linen as nn
import jax
import jax.numpy as jnp
import optax

from mjx_maml.agents.maml_config import BASELINES, Baseline  # noqa: F401  (re-exported)

VALUE_HIDDEN = (64, 64)  # tanh MLP of the "value" baseline
VALUE_FIT_STEPS = 100  # full-batch Adam steps per task and iteration
VALUE_FIT_LR = 1e-2
# Columns are divided by max(std, STD_FLOOR): a column that barely varies in the fitted samples
# (a resting object's coordinates vary by float noise) is not blown up into a huge input elsewhere.
STD_FLOOR = 1e-3
# garage's LinearFeatureBaseline: observations clipped to +-FEATURE_CLIP, time as t / TIME_SCALE.
FEATURE_CLIP = 10.0
TIME_SCALE = 100.0
ADVANTAGE_EPS = 1e-8  # added to the advantages' std before dividing (ProMP's normalisation)


def discounted_cumsum(x: jax.Array, discount: float) -> jax.Array:
    """y_t = sum_{k >= t} discount^(k - t) x_k along the last axis (..., T)."""

    def back(carry, x_t):
        carry = x_t + discount * carry
        return carry, carry

    _, y = jax.lax.scan(back, jnp.zeros(x.shape[:-1], x.dtype), jnp.moveaxis(x, -1, 0), reverse=True)
    return jnp.moveaxis(y, 0, -1)


def time_features(obs: jax.Array) -> jax.Array:
    """(E, T, 3) time features of (E, T, ...) samples: s, s^2, s^3 with s = t / TIME_SCALE (t the step index)."""
    t = jnp.broadcast_to(jnp.arange(obs.shape[1], dtype=obs.dtype)[None, :, None] / TIME_SCALE, obs.shape[:2] + (1,))
    return jnp.concatenate([t, t**2, t**3], axis=-1)


def linear_features(obs: jax.Array) -> jax.Array:
    """garage's LinearFeatureBaseline features of (E, T, O) observations -> (E, T, 2 O + 4).

    [clip(obs, -FEATURE_CLIP, FEATURE_CLIP), its square, the `time_features`, 1].
    """
    o = jnp.clip(obs, -FEATURE_CLIP, FEATURE_CLIP)
    return jnp.concatenate([o, o**2, time_features(obs), jnp.ones(obs.shape[:2] + (1,), obs.dtype)], axis=-1)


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


def fit_linear_baseline(features: jax.Array, returns: jax.Array, reg: float = 1e-5, weight: jax.Array | None = None) -> jax.Array:
    """Ridge regression of returns on features, retried with 10x larger reg while it is not finite.

    Args:
      features: (M, F) one row per sample; returns: (M,) discounted return-to-go.
      reg: the first ridge coefficient; tries reg * 10^k for k = 0..4 (garage's schedule).
      weight: (M,) per-sample weights (None: all 1).

    Returns:
      (F,) weights of the first finite solution (zeros if none is).
    """
    weighted = features if weight is None else features * weight[:, None]
    gram = weighted.T @ features
    rhs = weighted.T @ returns
    regs = reg * 10.0 ** jnp.arange(5, dtype=features.dtype)
    solutions = jax.vmap(lambda r: solve_spd(gram + r * jnp.eye(gram.shape[0], dtype=gram.dtype), rhs))(regs)
    finite = jnp.all(jnp.isfinite(solutions), axis=1)
    return jnp.where(finite.any(), solutions[jnp.argmax(finite)], 0.0)


def fit_standardized_ridge(features: jax.Array, returns: jax.Array, ridge: float, weight: jax.Array) -> jax.Array:
    """Ridge regression on standardised feature columns with an intercept; returns the (M,) fit.

    Columns are centred and divided by max(their (weighted) std over the fitted samples, STD_FLOOR),
    the returns centred; the ridge is `ridge` x the fitted sample count, so its strength does not
    depend on the data's size or units.

    Args:
      features: (M, F) rows; returns: (M,) targets; ridge: relative ridge (> 0); weight: (M,) 0/1
        sample weights of the fit (predictions are made for every row).
    """
    n = jnp.maximum(weight.sum(), 1.0)
    mean = (weight[:, None] * features).sum(0) / n
    std = jnp.sqrt((weight[:, None] * jnp.square(features - mean)).sum(0) / n)
    z = (features - mean) / jnp.maximum(std, STD_FLOOR)
    target_mean = (weight * returns).sum() / n
    gram = (z * weight[:, None]).T @ z + ridge * n * jnp.eye(z.shape[1], dtype=z.dtype)
    coef = solve_spd(gram, (z * weight[:, None]).T @ (returns - target_mean))
    return z @ coef + target_mean


def fit_value_net(features: jax.Array, returns: jax.Array, weight: jax.Array | None = None) -> jax.Array:
    """Fits a fresh tanh MLP (VALUE_HIDDEN) to standardised returns with VALUE_FIT_STEPS Adam steps.

    The net is initialised from the same fixed key every time, so the fit is a deterministic
    function of the task's data, like the linear baseline.

    Args:
      features: (M, F) `linear_features` rows; returns: (M,) discounted return-to-go.
      weight: (M,) per-sample weights of the fit (None: all 1).

    Returns:
      (M,) fitted values in return units.
    """
    net = nn.Sequential([layer for width in VALUE_HIDDEN for layer in (nn.Dense(width), jnp.tanh)] + [nn.Dense(1)])
    if weight is None:
        mean, std = returns.mean(), returns.std() + 1e-8
    else:
        n = jnp.maximum(weight.sum(), 1.0)
        mean = (weight * returns).sum() / n
        std = jnp.sqrt((weight * jnp.square(returns - mean)).sum() / n) + 1e-8
    target = (returns - mean) / std
    params = net.init(jax.random.PRNGKey(0), features[:1])
    optimizer = optax.adam(VALUE_FIT_LR)

    def squared_error(p):
        error = jnp.square(net.apply(p, features)[:, 0] - target)
        return jnp.mean(error) if weight is None else jnp.sum(weight * error) / jnp.maximum(weight.sum(), 1.0)

    def step(carry, _):
        params, opt_state = carry
        grads = jax.grad(squared_error)(params)
        updates, opt_state = optimizer.update(grads, opt_state)
        return (optax.apply_updates(params, updates), opt_state), None

    (params, _), _ = jax.lax.scan(step, (params, optimizer.init(params)), None, length=VALUE_FIT_STEPS)
    return net.apply(params, features)[:, 0] * std + mean


def gae(reward: jax.Array, value: jax.Array, gamma: float, lam: float) -> jax.Array:
    """Generalised advantage estimate for (E, T) rewards and baseline values (value after T is 0)."""
    next_value = jnp.concatenate([value[:, 1:], jnp.zeros_like(value[:, :1])], axis=1)
    return discounted_cumsum(reward + gamma * next_value - value, gamma * lam)


def fit_baseline(obs: jax.Array, returns: jax.Array, baseline: Baseline, ridge: float, weight: jax.Array | None = None) -> jax.Array:
    """(E, T) baseline values of one task's samples, fitted to `returns` (E, T) on the samples
    whose `weight` (E, T) is 1 (None: all) and predicted for every sample."""
    shape = returns.shape
    flat_weight = None if weight is None else weight.reshape(-1)
    if baseline == "time":
        features = time_features(obs)
    else:
        features = linear_features(obs)
    features = features.reshape(-1, features.shape[-1])
    y = returns.reshape(-1)
    if baseline == "linear":
        values = features @ fit_linear_baseline(features, y, weight=flat_weight)
    elif baseline == "value":
        values = fit_value_net(features, y, flat_weight)
    else:
        values = fit_standardized_ridge(features, y, ridge, jnp.ones_like(y) if flat_weight is None else flat_weight)
    return values.reshape(shape)


def baseline_values(obs: jax.Array, returns: jax.Array, baseline: Baseline, ridge: float, holdout: bool) -> jax.Array:
    """(E, T) values of every sample: one fit on all episodes, or (`holdout`) episode e's values from
    a fit on the other episodes, for each e."""
    if not holdout:
        return fit_baseline(obs, returns, baseline, ridge)
    episodes = returns.shape[0]
    others = 1.0 - jnp.eye(episodes, dtype=returns.dtype)[:, :, None] * jnp.ones_like(returns)[None]  # (E, E, T)
    per_fit = jax.vmap(lambda w: fit_baseline(obs, returns, baseline, ridge, w))(others)  # (E fits, E, T)
    return per_fit[jnp.arange(episodes), jnp.arange(episodes)]


def explained_variance(returns: jax.Array, values: jax.Array, weight: jax.Array | None = None) -> jax.Array:
    """1 - Var(returns - values) / Var(returns) over the samples (weighted by 0/1 `weight`)."""
    w = jnp.ones_like(returns) if weight is None else weight
    n = jnp.maximum(w.sum(), 1.0)

    def var(x):
        mean = (w * x).sum() / n
        return (w * jnp.square(x - mean)).sum() / n

    return 1.0 - var(returns - values) / jnp.maximum(var(returns), 1e-12)


def baseline_diagnostics(obs: jax.Array, reward: jax.Array, gamma: float, baseline: Baseline, ridge: float) -> tuple[jax.Array, jax.Array]:
    """(in-sample, held-out) explained variance of the baseline on one task's (E, T) samples.

    In-sample: fitted on all E episodes, scored on them. Held-out: fitted on the first E // 2
    episodes, scored on the others (E >= 2; NaN-free 0 weights give 0 for E = 1).
    """
    returns = discounted_cumsum(reward, gamma)
    in_sample = explained_variance(returns, fit_baseline(obs, returns, baseline, ridge))
    first_half = (jnp.arange(returns.shape[0]) < returns.shape[0] // 2).astype(returns.dtype)[:, None] * jnp.ones_like(returns)
    held_out_values = fit_baseline(obs, returns, baseline, ridge, first_half)
    held_out = explained_variance(returns, held_out_values, 1.0 - first_half)
    return in_sample, held_out


def task_advantages(
    obs: jax.Array, reward: jax.Array, gamma: float, lam: float, baseline: Baseline, ridge: float = 0.1, holdout: bool = False
) -> jax.Array:
    """Normalised GAE advantages of one task's episodes, with a baseline fitted on them.

    Args:
      obs: (E, T, O) observations; reward: (E, T) rewards.
      baseline: see the module docstring; ridge: relative ridge of "linear_std" and "time";
      holdout: cross-fit the baseline over episodes.

    Returns:
      (E, T) advantages with zero mean and unit std over the task's E * T samples (ProMP's
      normalisation).
    """
    returns = discounted_cumsum(reward, gamma)
    values = baseline_values(obs, returns, baseline, ridge, holdout)
    adv = gae(reward, values, gamma, lam)
    return (adv - adv.mean()) / (adv.std() + ADVANTAGE_EPS)
