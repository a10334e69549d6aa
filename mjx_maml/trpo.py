"""A trust-region (TRPO) step for any differentiable loss under a KL constraint, fully on device.

Schulman et al. 2015 / garage's `ConjugateGradientOptimizer`: the search direction solves F s = -g by
conjugate gradient, F being the Hessian of the mean KL at the current params (the Fisher information,
through whatever the KL depends on: for MAML the inner update, so Hessian-vector products are taken
through it), scaled to the KL bound's quadratic model, then shrunk by backtracking until the loss
decreases and the true KL is within the bound. Works on the flattened parameter vector
(`jax.flatten_util.ravel_pytree`). With `axis_name` (inside `shard_map`), `loss_fn` and `kl_fn` are
each device's local means and every value, gradient and Fisher-vector product is averaged over that
axis after differentiation (never differentiated through the collective), so every device takes the
identical step.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
from jax.flatten_util import ravel_pytree


class TRPOInfo(NamedTuple):
    """What one step did: `accepted` () bool, `kl` () the accepted step's KL (0 if rejected),
    `loss_before` / `loss_after` (), `step_fraction` () the accepted backtracking factor (0 if none),
    `grad_norm` () the loss gradient's norm, and why the line search shrank the step:
    `rejected_by_kl` () int, the tried steps whose KL exceeded the bound (or was not finite), and
    `rejected_by_loss` () int, those within the bound whose loss did not decrease."""

    accepted: jax.Array
    kl: jax.Array
    loss_before: jax.Array
    loss_after: jax.Array
    step_fraction: jax.Array
    grad_norm: jax.Array
    rejected_by_kl: jax.Array
    rejected_by_loss: jax.Array


def conjugate_gradient(matvec: Callable[[jax.Array], jax.Array], b: jax.Array, iters: int) -> jax.Array:
    """x with matvec(x) ~= b for a symmetric positive-definite operator, `iters` CG iterations from 0."""

    def body(_, carry):
        x, r, p, rr = carry
        ap = matvec(p)
        alpha = rr / jnp.maximum(jnp.vdot(p, ap), 1e-20)
        x, r = x + alpha * p, r - alpha * ap
        rr_new = jnp.vdot(r, r)
        return x, r, r + (rr_new / jnp.maximum(rr, 1e-20)) * p, rr_new

    x0 = jnp.zeros_like(b)
    return jax.lax.fori_loop(0, iters, body, (x0, b, b, jnp.vdot(b, b)))[0]


def trpo_step(
    loss_fn: Callable[[Any], jax.Array],
    kl_fn: Callable[[Any], jax.Array],
    params: Any,
    max_kl: float,
    cg_iters: int,
    cg_damping: float,
    line_search_steps: int,
    line_search_ratio: float,
    axis_name: str | None = None,
) -> tuple[Any, TRPOInfo]:
    """One TRPO step from `params`.

    Args:
      loss_fn: params -> () loss to decrease (e.g. minus the surrogate).
      kl_fn: params -> () mean KL(pi_old || pi_params), 0 with zero gradient at `params`.
      params: the current params (pytree).
      max_kl: the KL bound (nats).
      cg_iters: conjugate-gradient iterations; cg_damping: added multiple of the identity to F.
      line_search_steps: step sizes tried, line_search_ratio^k of the full step, k = 0..steps-1.
      axis_name: mesh axis to average over (None: `loss_fn` and `kl_fn` are already global).

    Returns:
      (new params, TRPOInfo); the params are unchanged if no tried step decreased the loss within
      the bound.
    """
    mean = (lambda x: jax.lax.pmean(x, axis_name)) if axis_name is not None else (lambda x: x)
    flat, unravel = ravel_pytree(params)
    loss_flat = lambda x: loss_fn(unravel(x))  # noqa: E731
    kl_flat = lambda x: kl_fn(unravel(x))  # noqa: E731
    loss0, grad = mean(jax.value_and_grad(loss_flat)(flat))
    kl_grad = jax.grad(kl_flat)

    def fisher_vector(v):
        return mean(jax.jvp(kl_grad, (flat,), (v,))[1]) + cg_damping * v

    direction = conjugate_gradient(fisher_vector, -grad, cg_iters)
    quadratic = jnp.vdot(direction, fisher_vector(direction))
    full_step = jnp.sqrt(2.0 * max_kl / jnp.maximum(quadratic, 1e-20)) * direction

    def try_step(carry):
        k, _, _, _, _, by_kl, by_loss = carry
        fraction = line_search_ratio ** k.astype(flat.dtype)
        candidate = flat + fraction * full_step
        loss, kl = mean((loss_flat(candidate), kl_flat(candidate)))
        within = (kl <= max_kl) & jnp.isfinite(kl)
        decreased = (loss < loss0) & jnp.isfinite(loss)
        ok = within & decreased
        return (k + 1, ok, jnp.where(ok, fraction, 0.0), jnp.where(ok, kl, 0.0), jnp.where(ok, loss, loss0),
                by_kl + ~within, by_loss + (within & ~decreased))

    def searching(carry):
        k, ok = carry[:2]
        return (k < line_search_steps) & ~ok

    zero, count = jnp.zeros((), flat.dtype), jnp.zeros((), jnp.int32)
    _, accepted, fraction, kl, loss, by_kl, by_loss = jax.lax.while_loop(
        searching, try_step, (count, jnp.zeros((), bool), zero, zero, loss0, count, count)
    )
    new_flat = flat + fraction * full_step
    return unravel(new_flat), TRPOInfo(accepted, kl, loss0, loss, fraction, jnp.linalg.norm(grad), by_kl, by_loss)
