"""Gaussian MLP policy: tanh hidden layers, a linear mean head and a state-independent log-std.

Actions are sampled from N(mean(obs), exp(log_std)**2) and the log-prob is taken on that
unclipped sample; the env receives `clip(a, -1, 1)` (and clips again itself). Clipping outside
the distribution keeps the Gaussian log-prob exact, as garage and ProMP do.
"""

from __future__ import annotations

import math
from typing import Any, Protocol, Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
from flax import struct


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


class PolicySettings(Protocol):
    """The fields of an algorithm's config that `make_policy` reads."""

    hidden_sizes: tuple[int, ...]
    init_log_std: float


@struct.dataclass
class Policy:
    """A GaussianMLP with its observation size: the one object every stage acts and learns through.

    `apply(params, obs)` and `log_prob(params, obs, action)` work on any leading batch axes of `obs`;
    `params` are the flax variables of `module`.
    """

    module: GaussianMLP = struct.field(pytree_node=False)
    observation_size: int = struct.field(pytree_node=False)

    def init(self, rng: jax.Array) -> Any:
        """Fresh params (flax's default initialisers; log-std at `module.init_log_std`)."""
        return self.module.init(rng, jnp.zeros((self.observation_size,), jnp.float32))

    def apply(self, params: Any, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
        """obs (..., O) -> (mean (..., A), log_std (A,))."""
        return self.module.apply(params, obs)

    def log_prob(self, params: Any, obs: jax.Array, action: jax.Array) -> jax.Array:
        """Log-density (nats) of `action` (..., A) at `obs` (..., O)."""
        mean, log_std = self.apply(params, obs)
        return gaussian_log_prob(mean, log_std, action)


def make_policy(config: PolicySettings, observation_size: int, action_size: int) -> Policy:
    """The policy of an algorithm config (its `hidden_sizes` and `init_log_std`) for an env's sizes."""
    module = GaussianMLP(action_size, tuple(config.hidden_sizes), config.init_log_std)
    return Policy(module, observation_size)
