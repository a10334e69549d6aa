"""Policy updates on one task's samples: the step MAML adapts with and the step PPO trains with.

`make_update(policy, optimizer, objective, n_steps)` is the update rule of the project: `n_steps`
full-batch optimiser steps on minus `objective` of a task's (E, T) samples, the sampling log-probs
`traj.logp` staying the ratio's denominator in every step. MAML's inner step is
`make_update(policy, optax.sgd(inner_lr), inner objective, ppo_epochs)` (plain params - lr * grad,
differentiable in the params, so the meta-gradient flows through it), or with `per_parameter_sgd`
(Meta-SGD's learned step sizes); the PPO-from-scratch baseline is the same rule with Adam and PPO's
clipped surrogate. `make_kl_update` is the same rule with each step's length chosen so the policy
moves by a target KL; `make_update(..., max_kl=c)` keeps the optimiser's step but shortens one that
would move the policy by more than KL c.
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


def _kl_along(policy: Policy, params: Any, direction: Any, obs: jax.Array) -> Callable[[jax.Array], jax.Array]:
    """s -> KL(pi_params || pi_{params + s * direction}), the mean over `obs` (..., O)."""
    return lambda s: policy.kl(params, jax.tree.map(lambda w, d: w + s * d, params, direction), obs)


def _refined(kl_at: Callable[[jax.Array], jax.Array], size: jax.Array, kl_target: float, most: float = jnp.inf):
    """`size` rescaled `KL_STEP_REFINEMENTS` times by sqrt(target / kl_at(size)), kept <= `most`."""
    for _ in range(KL_STEP_REFINEMENTS):
        size = jnp.minimum(most, size * jnp.sqrt(kl_target / jnp.maximum(kl_at(size), 1e-12)))
    return size


def kl_length(policy: Policy, params: Any, direction: Any, obs: jax.Array, kl_target: float) -> jax.Array:
    """The length s () at which params + s * direction moves the policy by KL(pi_params || pi_new) =
    `kl_target` (nats, mean over `obs` (..., O)): the quadratic model's sqrt(2 target / d'Fd), with the
    curvature d'Fd (the samples' Fisher information along d) by forward-mode differentiation, refined
    `KL_STEP_REFINEMENTS` times on the true KL. Differentiable in `params` and `direction`."""
    kl_at = _kl_along(policy, params, direction, obs)
    curvature = jax.grad(jax.grad(kl_at))(0.0)
    return _refined(kl_at, jnp.sqrt(2.0 * kl_target / jnp.maximum(curvature, 1e-12)), kl_target)


def capped_length(policy: Policy, params: Any, step: Any, obs: jax.Array, max_kl: float) -> jax.Array:
    """The fraction s in (0, 1] () of `step` that moves the policy by at most KL(pi_params || pi_new) =
    `max_kl` (nats, mean over `obs` (..., O)): 1 where the whole step stays within it, else the
    quadratic model's sqrt(max_kl / KL(1)) refined `KL_STEP_REFINEMENTS` times on the true KL:
    `KL_STEP_REFINEMENTS + 1` policy evaluations, cheaper than `kl_length`'s curvature (the
    meta-gradient's Hessian-vector products pass through this; benchmarks/RESULTS.md §11). Differentiable."""
    kl_at = _kl_along(policy, params, step, obs)
    return _refined(kl_at, jnp.minimum(1.0, jnp.sqrt(max_kl / jnp.maximum(kl_at(1.0), 1e-12))), max_kl, most=1.0)


def make_update(policy: Policy, optimizer: optax.GradientTransformation, objective: Objective, n_steps: int,
                max_kl: float = 0.0) -> Update:
    """`n_steps` full-batch steps of `optimizer` on minus `objective` of one task's samples.

    Args:
      policy: the policy whose log-probs of the stored actions enter the objective.
      optimizer: e.g. `optax.sgd(lr)` (MAML's inner step) or `optax.adam(lr)` (PPO from scratch).
      objective: the surrogate to maximise, of (new log-probs, sampling log-probs, advantages).
      n_steps: optimiser steps per update (`ppo_epochs`).
      max_kl: if > 0, each step that would move the policy by more than this KL (nats, mean over the
        task's samples, `capped_length`) is shortened to the length that moves it by `max_kl`; shorter
        steps are taken as the optimiser gives them. 0: every step as given.

    Returns:
      `update(params, opt_state, traj, adv) -> (params, opt_state)`, differentiable in `params`.
    """
    loss = _loss(policy, objective)

    def update(params, opt_state, traj: Trajectory, adv):
        def step(carry, _):
            p, o = carry
            updates, o = optimizer.update(jax.grad(loss)(p, traj, adv), o, p)
            if max_kl > 0:
                size = capped_length(policy, p, updates, traj.obs, max_kl)
                updates = jax.tree.map(lambda u: size * u, updates)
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

    The length is `kl_length`'s along the step direction d. Differentiable in `params` (the step
    length included). `opt_state` is passed through unchanged.
    """
    loss = _loss(policy, objective)

    def update(params, opt_state, traj: Trajectory, adv):
        def step(p, _):
            direction = jax.tree.map(jnp.negative, jax.grad(loss)(p, traj, adv))
            size = kl_length(policy, p, direction, traj.obs, kl_target)
            return jax.tree.map(lambda w, d: w + size * d, p, direction), None

        return jax.lax.scan(step, params, None, length=n_steps)[0], opt_state

    return update
