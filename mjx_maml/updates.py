"""Policy updates on one task's samples: the step MAML adapts with and the step PPO trains with.

`make_update(policy, optimizer, objective, n_steps)` is the one update rule of the project: `n_steps`
full-batch optimiser steps on minus `objective` of a task's (E, T) samples, the sampling log-probs
`traj.logp` staying the ratio's denominator in every step. MAML's inner step is
`make_update(policy, optax.sgd(inner_lr), inner objective, ppo_epochs)` (plain params - lr * grad,
differentiable in the params, so the meta-gradient flows through it); the PPO-from-scratch baseline
is the same rule with Adam and PPO's clipped surrogate.
"""

from __future__ import annotations

from typing import Any, Callable

import jax
import optax

from mjx_maml.policy import Policy
from mjx_maml.rollout import Trajectory

# (logp_new (E, T), logp_old (E, T), adv (E, T)) -> () surrogate to maximise.
Objective = Callable[[jax.Array, jax.Array, jax.Array], jax.Array]
# (params, opt_state, traj (E, T, ...), adv (E, T)) -> (params, opt_state), one task.
Update = Callable[[Any, Any, Trajectory, jax.Array], tuple[Any, Any]]


def make_update(policy: Policy, optimizer: optax.GradientTransformation, objective: Objective, n_steps: int) -> Update:
    """`n_steps` full-batch steps of `optimizer` on minus `objective` of one task's samples.

    Args:
      policy: the policy whose log-probs of the stored actions enter the objective.
      optimizer: e.g. `optax.sgd(lr)` (MAML's inner step) or `optax.adam(lr)` (PPO from scratch).
      objective: the surrogate to maximise, of (new log-probs, sampling log-probs, advantages).
      n_steps: optimiser steps per update (`ppo_epochs`).

    Returns:
      `update(params, opt_state, traj, adv) -> (params, opt_state)`, differentiable in `params`.
    """

    def loss(params, traj: Trajectory, adv):
        return -objective(policy.log_prob(params, traj.obs, traj.action), traj.logp, adv)

    def update(params, opt_state, traj: Trajectory, adv):
        def step(carry, _):
            p, o = carry
            updates, o = optimizer.update(jax.grad(loss)(p, traj, adv), o, p)
            return (optax.apply_updates(p, updates), o), None

        return jax.lax.scan(step, (params, opt_state), None, length=n_steps)[0]

    return update
