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

from mjx_maml.normalization import ObsStats


class GaussianMLP(nn.Module):
    """obs (..., obs_size) -> (mean (..., action_size), log_std (action_size,)).

    Attributes:
      action_size: number of action dimensions (4 for Meta-World).
      hidden_sizes: width of each tanh hidden layer (garage/ProMP MAML: (100, 100)).
      init_log_std: initial value of every entry of the log-std parameter (log of the std, in
        action units; 0.0 is std 1).
      output_init_scale: std of the mean head's initial weights relative to flax's default (LeCun
        normal, i.e. variance scaling 1 over fan-in); 1.0 is flax's default, small values start the
        action mean near 0 everywhere.
      context_size: CAVIA's context: a parameter `context` (context_size,), initialised at 0, fed to the
        first layer beside the observation (0: none).
    """

    action_size: int
    hidden_sizes: Sequence[int] = (100, 100)
    init_log_std: float = 0.0
    output_init_scale: float = 1.0
    context_size: int = 0

    @nn.compact
    def __call__(self, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
        x = obs
        if self.context_size:
            context = self.param("context", nn.initializers.zeros, (self.context_size,))
            x = jnp.concatenate([x, jnp.broadcast_to(context, x.shape[:-1] + context.shape)], axis=-1)
        for width in self.hidden_sizes:
            x = jnp.tanh(nn.Dense(width)(x))
        head_init = nn.initializers.variance_scaling(self.output_init_scale**2, "fan_in", "truncated_normal")
        mean = nn.Dense(self.action_size, kernel_init=head_init)(x)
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


def gaussian_kl(mean_p: jax.Array, log_std_p: jax.Array, mean_q: jax.Array, log_std_q: jax.Array) -> jax.Array:
    """KL(N(mean_p, std_p^2) || N(mean_q, std_q^2)) of diagonal Gaussians, summed over the last axis (nats)."""
    var_p, var_q = jnp.exp(2.0 * log_std_p), jnp.exp(2.0 * log_std_q)
    return jnp.sum(log_std_q - log_std_p + (var_p + jnp.square(mean_p - mean_q)) / (2.0 * var_q) - 0.5, axis=-1)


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
    output_init_scale: float
    context_size: int


@struct.dataclass
class Policy:
    """A GaussianMLP behind an optional observation standardisation: the one object every stage acts
    and learns through.

    `apply(params, obs)`, `log_prob(params, obs, action)` and `kl(params_p, params_q, obs)` take raw
    observations with any leading batch axes; `params` are the flax variables of `module`. With
    `obs_stats` set, observations are standardised by them first (`normalization.ObsStats`).
    """

    module: GaussianMLP = struct.field(pytree_node=False)
    observation_size: int = struct.field(pytree_node=False)
    obs_stats: ObsStats | None = None

    def init(self, rng: jax.Array) -> Any:
        """Fresh params (flax's initialisers, the mean head's scaled; log-std at `module.init_log_std`)."""
        return self.module.init(rng, jnp.zeros((self.observation_size,), jnp.float32))

    def with_obs_stats(self, obs_stats: ObsStats | None) -> Policy:
        """The same network behind standardisation with `obs_stats` (None: raw observations)."""
        return self.replace(obs_stats=obs_stats)

    def apply(self, params: Any, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
        """obs (..., O) -> (mean (..., A), log_std (A,))."""
        if self.obs_stats is not None:
            obs = self.obs_stats.normalize(obs)
        return self.module.apply(params, obs)

    def log_prob(self, params: Any, obs: jax.Array, action: jax.Array) -> jax.Array:
        """Log-density (nats) of `action` (..., A) at `obs` (..., O)."""
        mean, log_std = self.apply(params, obs)
        return gaussian_log_prob(mean, log_std, action)

    def kl(self, params_p: Any, params_q: Any, obs: jax.Array) -> jax.Array:
        """Mean over the samples `obs` (..., O) of KL(pi_p(.|o) || pi_q(.|o)) in nats."""
        mean_p, log_std_p = self.apply(params_p, obs)
        mean_q, log_std_q = self.apply(params_q, obs)
        return jnp.mean(gaussian_kl(mean_p, log_std_p, mean_q, log_std_q))


def make_policy(config: PolicySettings, observation_size: int, action_size: int) -> Policy:
    """The policy of an algorithm config (`hidden_sizes`, `init_log_std`, `output_init_scale`,
    `context_size`) for an env's sizes, on raw observations (bind statistics with `Policy.with_obs_stats`)."""
    module = GaussianMLP(action_size, tuple(config.hidden_sizes), config.init_log_std, config.output_init_scale,
                         config.context_size)
    return Policy(module, observation_size)
