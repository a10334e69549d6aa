"""Surrogate objectives (to maximise) of one task's samples, shapes (E, T) for E episodes of T steps.

`logp_new` is the log-prob of the stored actions under the params being optimised, `logp_old` the
stored log-prob under the params that sampled them (a constant: it is wrapped in stop_gradient).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_maml.agents.maml_config import ESTIMATORS, Estimator


def clipped_surrogate(ratio: jax.Array, adv: jax.Array, clip: float) -> jax.Array:
    """PPO's mean(min(ratio A, clip(ratio, 1 - clip, 1 + clip) A))."""
    return jnp.mean(jnp.minimum(ratio * adv, jnp.clip(ratio, 1.0 - clip, 1.0 + clip) * adv))


def dice_objective(logp_new: jax.Array, logp_old: jax.Array, adv: jax.Array) -> jax.Array:
    """Loaded DiCE: mean over episodes of sum_t (exp(W_t) - exp(W_{t-1})) A_t / T.

    W_t = sum_{t' <= t} (logp_new - logp_old) and W_{-1} = 0. At logp_new == logp_old, exp(W_t) is
    DiCE's magic operator on the cumulative log-prob (value 1, derivatives of exp); away from it,
    exp(W_t) is the importance weight of the episode prefix. No clipping.
    """
    w = jnp.cumsum(logp_new - jax.lax.stop_gradient(logp_old), axis=-1)
    weight = jnp.exp(w)
    prev = jnp.concatenate([jnp.ones_like(weight[..., :1]), weight[..., :-1]], axis=-1)
    return jnp.mean((weight - prev) * adv)


def inner_objective(
    estimator: Estimator, logp_new: jax.Array, logp_old: jax.Array, adv: jax.Array, clip: float
) -> jax.Array:
    """The adaptation objective of one task; `clip` 0: unclipped.

    - lvc: ProMP's low-variance curvature ratio exp(logp_new - sg(logp_old)), clipped at `clip`.
    - naive: the likelihood-ratio surrogate through the linearised ratio 1 + logp_new - sg(logp_old),
      clipped at `clip` (its first gradient is the policy gradient, its Hessian lacks the score outer
      product).
    - dice: `dice_objective`, never clipped.
    """
    log_ratio = logp_new - jax.lax.stop_gradient(logp_old)
    if estimator in ("lvc", "naive"):
        ratio = jnp.exp(log_ratio) if estimator == "lvc" else 1.0 + log_ratio
        return clipped_surrogate(ratio, adv, clip) if clip else jnp.mean(ratio * adv)
    if estimator == "dice":
        return dice_objective(logp_new, logp_old, adv)
    raise ValueError(f"unknown estimator {estimator!r}; allowed: {ESTIMATORS}")


def outer_objective(logp_new: jax.Array, logp_old: jax.Array, adv: jax.Array, clip: float) -> jax.Array:
    """PPO clipped surrogate of the post-adaptation samples, ratio exp(logp_new - sg(logp_old))."""
    return clipped_surrogate(jnp.exp(logp_new - jax.lax.stop_gradient(logp_old)), adv, clip)


def surrogate(logp_new: jax.Array, logp_old: jax.Array, adv: jax.Array) -> jax.Array:
    """The likelihood-ratio surrogate mean(exp(logp_new - sg(logp_old)) A), unclipped (TRPO's)."""
    return jnp.mean(jnp.exp(logp_new - jax.lax.stop_gradient(logp_old)) * adv)
