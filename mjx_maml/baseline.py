"""PPO from scratch on the meta-test task variants: the paper's "PPO 5 / 500 steps" baseline.

Every variant gets its own randomly initialised policy (the run's network, `policy.make_policy`) and
is trained alone for U updates, all variants batched in one jitted `lax.scan` over updates
(`mjx_maml.adaptation.update_curve`). One update = E fresh stochastic episodes with the current
params, per-variant advantages (the run's), then `PPOConfig.epochs` full-batch steps of the optimiser
on minus PPO's clipped surrogate (`losses.outer_objective`, `PPOConfig.clip`) of that data
(`mjx_maml.updates.make_update`). The deterministic evaluation after each update is the same as
MAML-PPO's.

Optimiser: Adam (default, lr 3e-4) because that is how PPO is run from scratch (Schulman et al. 2017,
garage's and the paper's PPO baselines); with a random init, plain SGD at the inner lr of MAML makes a
weaker baseline. `optimizer="sgd"` uses `optax.sgd(lr)`, i.e. exactly MAML's inner update
(params - lr * grad) applied to random params, for the like-for-like comparison.
"""

from __future__ import annotations

from typing import Any

import jax
import optax

from mjx_maml import losses
from mjx_maml.baseline_config import OPTIMIZERS, Optimizer, PPOConfig  # noqa: F401  (re-exported)
from mjx_maml.policy import Policy
from mjx_maml.updates import Update, make_update


def make_optimizer(config: PPOConfig) -> optax.GradientTransformation:
    return optax.adam(config.lr) if config.optimizer == "adam" else optax.sgd(config.lr)


def make_ppo_update(policy: Policy, optimizer: optax.GradientTransformation, ppo_epochs: int, clip: float) -> Update:
    """One PPO update of one task: `ppo_epochs` optimiser steps on minus `losses.outer_objective`."""
    return make_update(policy, optimizer, lambda new, old, adv: losses.outer_objective(new, old, adv, clip), ppo_epochs)


def init_params(policy: Policy, rng: jax.Array, n_tasks: int) -> Any:
    """(n_tasks,)-batched fresh policy params, one independent random init per task."""
    return jax.vmap(policy.init)(jax.random.split(rng, n_tasks))
