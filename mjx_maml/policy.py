"""Gaussian MLP policy: tanh hidden layers, a linear mean head and a state-independent log-std.

Actions are sampled from N(mean(obs), exp(log_std)**2) and the log-prob is taken on that
unclipped sample; the env receives `clip(a, -1, 1)` (and clips again itself). Clipping outside
the distribution keeps the Gaussian log-prob exact, as garage and ProMP do.
"""

from __future__ import annotations

import math
from typing import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp


class GaussianMLP(nn.Module):
    """obs (..., obs_size) -> (mean (..., action_size), log_std (action_size,)).

    Attributes:
      action_size: number of action dimensions (4 for Meta-World).
      hidden_sizes: width of each tanh hidden layer (garage/ProMP MAML: (100, 100)).
      init_log_std: initial value of every entry of the log-std parameter (log of the std, in
        action units; 0.0 is std 1).
    """

    action_size: int
    hidden_sizes: Sequence[int] = (100, 100)
    init_log_std: float = 0.0

    @nn.compact
    def __call__(self, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
        x = obs
        for width in self.hidden_sizes:
            x = jnp.tanh(nn.Dense(width)(x))
        mean = nn.Dense(self.action_size)(x)
        log_std = self.param("log_std", nn.initializers.constant(self.init_log_std), (self.action_size,))
        return mean, log_std


def gaussian_log_prob(mean: jax.Array, log_std: jax.Array, action: jax.Array) -> jax.Array:
    """Diagonal Gaussian log-density summed over the last (action) axis.

    Args:
      mean: (..., A) mean; log_std: (A,) or broadcastable; action: (..., A) unclipped sample.

    Returns:
      (...) log-prob in nats.
    """
    z = (action - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * z**2 - log_std - 0.5 * math.log(2.0 * math.pi), axis=-1)


def sample_action(rng: jax.Array, mean: jax.Array, log_std: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Draws a ~ N(mean, exp(log_std)^2).

    Returns:
      (action (..., A) unclipped, log_prob (...) of that unclipped action).
    """
    action = mean + jnp.exp(log_std) * jax.random.normal(rng, mean.shape, mean.dtype)
    return action, gaussian_log_prob(mean, log_std, action)


def action_log_prob(policy: GaussianMLP, params, obs: jax.Array, action: jax.Array) -> jax.Array:
    """Log-density (nats) of `action` (..., A) under `policy` with `params` at `obs` (..., O)."""
    mean, log_std = policy.apply(params, obs)
    return gaussian_log_prob(mean, log_std, action)
