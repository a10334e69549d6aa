"""PPO from scratch on the meta-test task variants: the paper's "PPO 5 / 500 steps" baseline.

Every variant gets its own randomly initialised policy (the run's network, `policy.make_policy`) and
is trained alone for U updates, all variants batched in one jitted `lax.scan` over updates
(`mjx_maml.adaptation.update_curve`). One update = E fresh stochastic episodes with the current
params, per-variant advantages (the run's), then `ppo_epochs` full-batch steps of the optimiser on
minus PPO's clipped surrogate (`losses.outer_objective`, the run's clip) of that data
(`mjx_maml.updates.make_update`). The deterministic evaluation after each update is the same as
MAML-PPO's.

Optimiser: Adam (default, lr 3e-4) because that is how PPO is run from scratch (Schulman et al. 2017,
garage's and the paper's PPO baselines); with a random init, plain SGD at the inner lr of MAML makes a
weaker baseline. `optimizer="sgd"` uses `optax.sgd(lr)`, i.e. exactly MAML's inner update
(params - lr * grad) applied to random params, for the like-for-like comparison.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

import jax
import optax

from mjx_maml import losses
from mjx_maml.policy import Policy
from mjx_maml.updates import Update, make_update

Optimizer = Literal["adam", "sgd"]
OPTIMIZERS: tuple[str, ...] = ("adam", "sgd")


@dataclasses.dataclass(frozen=True)
class PPOConfig:
    """The from-scratch PPO baseline.

    Attributes:
      steps: update counts to report (the table's "PPO <s> steps" rows); max(steps) updates are run.
      optimizer: "adam" (Adam, as PPO is run from scratch) or "sgd" (MAML's inner SGD step).
      lr: the optimiser's step size.
      variants: variants per family trained (the first ones of the evaluated set; 0: all of them).
        PPO's 500 sequential updates cost ~100x MAML's adaptation, so on a CPU fewer variants keep
        the baseline affordable (its intervals widen accordingly).
    """

    steps: tuple[int, ...] = (5, 500)
    optimizer: Optimizer = "adam"
    lr: float = 3e-4
    variants: int = 0

    def __post_init__(self):
        if not self.steps or any(not isinstance(s, int) or s < 0 for s in self.steps):
            raise ValueError(f"ppo steps must be a non-empty tuple of integers >= 0; got {self.steps!r}")
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"unknown ppo optimizer {self.optimizer!r}; allowed: {', '.join(OPTIMIZERS)}")
        if not self.lr > 0:
            raise ValueError(f"ppo lr must be > 0; got {self.lr!r}")
        if not isinstance(self.variants, int) or self.variants < 0:
            raise ValueError(f"ppo variants must be >= 0 (0: all); got {self.variants!r}")

    @property
    def n_updates(self) -> int:
        return max(self.steps)


def make_optimizer(config: PPOConfig) -> optax.GradientTransformation:
    return optax.adam(config.lr) if config.optimizer == "adam" else optax.sgd(config.lr)


def make_ppo_update(policy: Policy, optimizer: optax.GradientTransformation, ppo_epochs: int, clip: float) -> Update:
    """One PPO update of one task: `ppo_epochs` optimiser steps on minus `losses.outer_objective`."""
    return make_update(policy, optimizer, lambda new, old, adv: losses.outer_objective(new, old, adv, clip), ppo_epochs)


def init_params(policy: Policy, rng: jax.Array, n_tasks: int) -> Any:
    """(n_tasks,)-batched fresh policy params, one independent random init per task."""
    return jax.vmap(policy.init)(jax.random.split(rng, n_tasks))
