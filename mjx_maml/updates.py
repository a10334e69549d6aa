"""Policy updates on one task's samples: the step MAML adapts with and the step PPO trains with.

`make_update(policy, optimizer, objective, n_steps)` is the update rule of the project: `n_steps`
full-batch optimiser steps on minus `objective` of a task's (E, T) samples, the sampling log-probs
`traj.logp` staying the ratio's denominator in every step. MAML's inner step is
`make_update(policy, optax.sgd(inner_lr), inner objective, ppo_epochs)` (plain params - lr * grad,
differentiable in the params, so the meta-gradient flows through it), or with `per_parameter_sgd`
(Meta-SGD's learned step sizes); the PPO-from-scratch baseline is the same rule with Adam and PPO's
clipped surrogate. `make_kl_update` is the same rule with each step's length chosen so the policy
moves by a target KL.
"""

from __future__ import annotations

from typing import Any, Callable

import jax
import jax.numpy as jnp
import optax

from mjx_maml.policy import Policy
from mjx_maml.rollout import Trajectory

# (logp_new (E, T), logp_old (E, T), adv (E, T)) -> () surrogate to maximise.
Objective = Callable[[jax.Array, jax.Array, jax.Array], jax.Array]
# (params, opt_state, traj (E, T, ...), adv (E, T)) -> (params, opt_state), one task.
Update = Callable[[Any, Any, Trajectory, jax.Array], tuple[Any, Any]]

# Fixed-point refinements of a KL-targeted step: the step length s is first set from the quadratic
# model KL(s) = s^2 d'Fd / 2, then rescaled by sqrt(target / KL(s)) this many times.
KL_STEP_REFINEMENTS = 2


def _loss(policy: Policy, objective: Objective):
    def loss(params, traj: Trajectory, adv):
        return -objective(policy.log_prob(params, traj.obs, traj.action), traj.logp, adv)

    return loss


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
    loss = _loss(policy, objective)

    def update(params, opt_state, traj: Trajectory, adv):
        def step(carry, _):
            p, o = carry
            updates, o = optimizer.update(jax.grad(loss)(p, traj, adv), o, p)
            return (optax.apply_updates(p, updates), o), None

        return jax.lax.scan(step, (params, opt_state), None, length=n_steps)[0]

    return update


def per_parameter_sgd(step_sizes: Any) -> optax.GradientTransformation:
    """SGD with one step size per parameter entry (Meta-SGD): updates = -step_sizes * grads.

    `step_sizes` is a pytree like the params (it may be traced: the meta-gradient reaches it).
    """

    def update(grads, state, params=None):
        del params
        return jax.tree.map(lambda lr, g: -lr * g, step_sizes, grads), state

    return optax.GradientTransformation(lambda params: optax.EmptyState(), update)


def make_kl_update(policy: Policy, objective: Objective, n_steps: int, kl_target: float) -> Update:
    """`n_steps` steps along minus the objective's gradient, each as long as moves the policy by
    KL(pi_before || pi_after) = `kl_target` (nats, mean over the task's samples).

    The length comes from the quadratic model of the KL along the step direction d (its curvature
    d'Fd, the Fisher information of the samples' action distributions, computed exactly by
    forward-mode differentiation), refined `KL_STEP_REFINEMENTS` times on the true KL. Differentiable
    in `params` (the step length included). `opt_state` is passed through unchanged.
    """
    loss = _loss(policy, objective)

    def update(params, opt_state, traj: Trajectory, adv):
        def step(p, _):
            direction = jax.tree.map(jnp.negative, jax.grad(loss)(p, traj, adv))

            def kl_at(s):
                return policy.kl(p, jax.tree.map(lambda w, d: w + s * d, p, direction), traj.obs)

            curvature = jax.grad(jax.grad(kl_at))(0.0)
            size = jnp.sqrt(2.0 * kl_target / jnp.maximum(curvature, 1e-12))
            for _ in range(KL_STEP_REFINEMENTS):
                size = size * jnp.sqrt(kl_target / jnp.maximum(kl_at(size), 1e-12))
            return jax.tree.map(lambda w, d: w + size * d, p, direction), None

        return jax.lax.scan(step, params, None, length=n_steps)[0], opt_state

    return update
