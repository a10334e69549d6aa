"""MAML with PPO inner and outer updates, fully on device.

One meta-iteration (`MetaLearner.meta_iteration`, a single jitted function):

  1. sample `meta_batch_size` train tasks per family from the TaskSet (family-major),
  2. roll out `episodes_per_task` episodes per task with theta (pre-adaptation),
  3. per task: linear-baseline GAE, then `adapt_steps * ppo_epochs` differentiable SGD steps on the
     inner surrogate -> phi_i(theta),
  4. roll out fresh episodes of the same tasks with each phi_i (post-adaptation),
  5. `outer_epochs` Adam steps on the PPO surrogate of the post-adaptation data, differentiated
     w.r.t. theta through the inner updates (full second order unless estimator="first_order").

All inner steps reuse the pre-adaptation data, with the sampling log-probs as the ratio's
denominator; each outer epoch recomputes phi(theta) from that stored data.

Scale-out: the meta-batch is split over the devices of a 1-D `jax.sharding.Mesh` (axis "batch")
with `jax.shard_map`: every device gets `meta_batch_size / n_devices` tasks of every family (so each
device's env batch is family-major), theta and Adam's state are replicated, and the meta-gradient is
averaged across devices (`lax.pmean`) before the replicated Adam step. Tasks and per-task noise keys
are drawn for the whole meta-batch first, so any device count computes the same meta-iteration.
The mesh may span several hosts (`jax.distributed`).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, NamedTuple, Protocol

import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import struct
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from envs.core import BatchEnv
from mjx_maml import advantages, losses
from mjx_maml.policy import GaussianMLP, action_log_prob
from mjx_maml.rollout import Trajectory, episode_stats, rollout


BATCH_AXIS = "batch"


def device_mesh(n_devices: int | None = None) -> Mesh:
    """A 1-D mesh over the first `n_devices` of `jax.devices()` (all of them, every host's, by default)."""
    devices = jax.devices()
    n = len(devices) if n_devices is None else n_devices
    if not 1 <= n <= len(devices):
        raise ValueError(f"n_devices must be in [1, {len(devices)}] (the devices JAX sees); got {n_devices}")
    return Mesh(np.asarray(devices[:n]), (BATCH_AXIS,))


class TaskSet(Protocol):
    """What the trainer needs from `envs.task_sets.TaskSet`."""

    train_families: tuple[str, ...]

    def sample(self, rng: jax.Array, split: str, tasks_per_family: int) -> Any: ...


@dataclasses.dataclass(frozen=True)
class MAMLConfig:
    """Hyper-parameters of the algorithm (defaults: ProMP / the paper unless noted).

    Attributes:
      meta_batch_size: tasks sampled per family per meta-iteration.
      episodes_per_task: episodes rolled out per task, before and again after adaptation.
      horizon: env steps per episode (at most the env's episode_length, 500 in Meta-World).
      hidden_sizes: widths of the policy's tanh hidden layers.
      init_log_std: initial log of the policy's action std.
      adapt_steps: inner PPO updates; each is `ppo_epochs` full-batch SGD steps.
      ppo_epochs: SGD steps per inner PPO update.
      inner_lr: inner SGD step size (plain params - lr * grad).
      outer_lr: Adam step size of the meta-update.
      outer_epochs: Adam steps per meta-iteration on the same data.
      clip: PPO ratio clip (inner and outer).
      estimator: inner-loss estimator, one of lvc, naive, dice, first_order (see `losses`).
      gamma: discount.
      gae_lambda: GAE lambda (1.0: Monte-Carlo returns minus the baseline, as garage's MAML).
      baseline: per-task baseline, "linear" (garage/ProMP feature regression) or "value" (a small
        MLP fitted per task and iteration, see `advantages.fit_value_net`).
    """

    meta_batch_size: int = 20
    episodes_per_task: int = 10
    horizon: int = 500
    hidden_sizes: tuple[int, ...] = (100, 100)
    init_log_std: float = 0.0
    adapt_steps: int = 1
    ppo_epochs: int = 3
    inner_lr: float = 0.01
    outer_lr: float = 0.01
    outer_epochs: int = 1
    clip: float = 0.1
    estimator: losses.Estimator = "lvc"
    gamma: float = 0.99
    gae_lambda: float = 1.0
    baseline: advantages.Baseline = "linear"

    def __post_init__(self):
        for name in ("meta_batch_size", "episodes_per_task", "horizon", "adapt_steps", "ppo_epochs", "outer_epochs"):
            value = getattr(self, name)
            if not isinstance(value, int) or value <= 0:
                raise ValueError(f"{name} must be a positive integer; got {value!r}")
        if not self.hidden_sizes or any(not isinstance(w, int) or w <= 0 for w in self.hidden_sizes):
            raise ValueError(f"hidden_sizes must be a non-empty tuple of positive integers; got {self.hidden_sizes!r}")
        for name in ("inner_lr", "outer_lr", "clip"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0; got {getattr(self, name)!r}")
        for name in ("gamma", "gae_lambda"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1]; got {getattr(self, name)!r}")
        if self.estimator not in losses.ESTIMATORS:
            raise ValueError(f"unknown estimator {self.estimator!r}; allowed: {', '.join(losses.ESTIMATORS)}")
        if self.baseline not in advantages.BASELINES:
            raise ValueError(f"unknown baseline {self.baseline!r}; allowed: {', '.join(advantages.BASELINES)}")


@struct.dataclass
class TrainState:
    """Everything a checkpoint holds: theta, Adam's state, the running PRNGKey and the iteration."""

    params: Any
    opt_state: Any
    rng: jax.Array
    iteration: jax.Array


class MetaLearner(NamedTuple):
    """The pure functions of one configured trainer.

    Attributes:
      init: `(rng) -> TrainState` fresh theta and Adam state; rng is kept as the running key.
      meta_iteration: jitted `(train_state, rng) -> (train_state, metrics)`.
      adapt: `(theta, traj, adv) -> phi` batched over the task axis (for evaluation and tests).
      meta_loss: `(theta, pre, pre_adv, post, post_adv) -> scalar` whose grad is the meta-gradient.
      policy: the flax module.
      env_steps_per_iteration: pre- plus post-adaptation env steps of one meta-iteration (all devices).
    """

    init: Callable
    meta_iteration: Callable
    adapt: Callable
    meta_loss: Callable
    policy: GaussianMLP
    env_steps_per_iteration: int


def make_inner_sgd(config: MAMLConfig, policy: GaussianMLP, n_steps: int) -> Callable:
    """The inner update of one task: `(params, traj, adv) -> params` after `n_steps` full-batch SGD steps.

    Each step is `params - config.inner_lr * grad` of minus `losses.inner_objective(config.estimator)`
    (clip `config.clip`) on the task's (E, T) samples `traj` with advantages `adv` (E, T); `traj.logp`
    (the sampling log-probs) stays the ratio's denominator in every step. Differentiable in `params`.
    """

    def inner_loss(params, traj: Trajectory, adv):
        logp = action_log_prob(policy, params, traj.obs, traj.action)
        return -losses.inner_objective(config.estimator, logp, traj.logp, adv, config.clip)

    def update(params, traj: Trajectory, adv):
        def sgd_step(p, _):
            grads = jax.grad(inner_loss)(p, traj, adv)
            return jax.tree.map(lambda w, g: w - config.inner_lr * g, p, grads), None

        return jax.lax.scan(sgd_step, params, None, length=n_steps)[0]

    return update


def make_meta_learner(config: MAMLConfig, env: BatchEnv, task_set: TaskSet, mesh: Mesh | None = None) -> MetaLearner:
    """Builds the trainer.

    Args:
      config: hyper-parameters.
      env: one device's batch env: it steps (meta_batch_size / n_devices) * episodes_per_task envs of
        every family of `task_set.train_families` at once (family-major).
      task_set: where tasks are sampled from.
      mesh: devices the meta-batch is split over (default: the first device alone).
    """
    mesh = device_mesh(1) if mesh is None else mesh
    n_devices = mesh.devices.size
    if config.meta_batch_size % n_devices:
        raise ValueError(
            f"meta_batch_size {config.meta_batch_size} does not divide over {n_devices} devices; "
            f"use a multiple of {n_devices}"
        )
    n_families = len(task_set.train_families)
    local_tasks_per_family = config.meta_batch_size // n_devices
    n_tasks = n_families * local_tasks_per_family  # per device
    if env.batch_size != n_tasks * config.episodes_per_task:
        raise ValueError(
            f"env.batch_size {env.batch_size} != families ({n_families}) x meta_batch_size / devices "
            f"({local_tasks_per_family}) x episodes_per_task ({config.episodes_per_task})"
        )
    if config.horizon > env.episode_length:
        raise ValueError(f"horizon {config.horizon} exceeds the env's episode_length {env.episode_length}")
    policy = GaussianMLP(env.action_size, tuple(config.hidden_sizes), config.init_log_std)
    optimizer = optax.adam(config.outer_lr)

    inner_sgd = make_inner_sgd(config, policy, config.adapt_steps * config.ppo_epochs)

    def adapt_one(theta, traj: Trajectory, adv):
        """phi(theta) of one task from its (E, T) pre-adaptation samples."""
        phi = inner_sgd(theta, traj, adv)
        if config.estimator == "first_order":
            phi = jax.tree.map(lambda t, p: t + jax.lax.stop_gradient(p - t), theta, phi)
        return phi

    adapt = jax.vmap(adapt_one, in_axes=(None, 0, 0))

    def meta_loss(theta, pre: Trajectory, pre_adv, post: Trajectory, post_adv):
        """Minus the mean over tasks of the outer PPO surrogate of phi_i(theta) on post_i."""
        phi = adapt(theta, pre, pre_adv)
        logp = jax.vmap(action_log_prob, in_axes=(None, 0, 0, 0))(policy, phi, post.obs, post.action)
        per_task = jax.vmap(losses.outer_objective, in_axes=(0, 0, 0, None))(logp, post.logp, post_adv, config.clip)
        return -per_task.mean()

    def task_advantages(traj: Trajectory):
        return jax.vmap(advantages.task_advantages, in_axes=(0, 0, None, None, None))(
            traj.obs, traj.reward, config.gamma, config.gae_lambda, config.baseline
        )

    def init(rng: jax.Array) -> TrainState:
        init_rng, rng = jax.random.split(rng)
        params = policy.init(init_rng, jnp.zeros((env.observation_size,), jnp.float32))
        return TrainState(params, optimizer.init(params), rng, jnp.zeros((), jnp.int32))

    def device_major(x):
        """(F * K, ...) family-major -> (D * F * K/D, ...): device blocks, each family-major."""
        x = x.reshape((n_families, n_devices, local_tasks_per_family) + x.shape[1:])
        return jnp.swapaxes(x, 0, 1).reshape((-1,) + x.shape[3:])

    def device_iteration(params, opt_state, tasks, pre_rngs, post_rngs):
        """One device's share: its tasks' rollouts and adaptation; the gradient averaged over devices."""
        env_tasks = jax.tree.map(lambda x: jnp.repeat(x, config.episodes_per_task, axis=0), tasks)
        theta_per_task = jax.tree.map(lambda x: jnp.broadcast_to(x, (n_tasks,) + x.shape), params)

        def phase(policy_params, rngs):
            """Rolls out with per-task `policy_params`; the adapted phi of that data is the next phase's."""
            traj = rollout(env, policy.apply, policy_params, env_tasks, rngs, config.horizon)
            adv = task_advantages(traj)
            return adapt(params, traj, adv), (traj, adv)

        # Pre- then post-adaptation as one scan of two phases, so the env's step (most of the
        # program) is compiled once, not twice; the second phase's adaptation is discarded.
        _, (trajs, advs) = jax.lax.scan(phase, theta_per_task, jnp.stack([pre_rngs, post_rngs]))
        pre, post = (jax.tree.map(lambda x, i=i: x[i], trajs) for i in (0, 1))
        pre_adv, post_adv = advs[0], advs[1]

        def outer_epoch(carry, _):
            params, opt_state = carry
            loss, grads = jax.value_and_grad(meta_loss)(params, pre, pre_adv, post, post_adv)
            loss, grads = jax.lax.pmean((loss, grads), BATCH_AXIS)
            updates, opt_state = optimizer.update(grads, opt_state, params)
            return (optax.apply_updates(params, updates), opt_state), (loss, optax.tree.norm(grads))

        (new_params, opt_state), (loss, grad_norm) = jax.lax.scan(
            outer_epoch, (params, opt_state), None, length=config.outer_epochs
        )
        pre_return, pre_success = episode_stats(pre)
        post_return, post_success = episode_stats(post)
        metrics = {
            "pre_return": pre_return.mean(),
            "post_return": post_return.mean(),
            "pre_success": pre_success.mean(),
            "post_success": post_success.mean(),
            "post_success_per_family": post_success.reshape(n_families, -1).mean(-1),
        }
        metrics = jax.lax.pmean(metrics, BATCH_AXIS)
        metrics.update(outer_loss=loss[0], grad_norm=grad_norm[0], policy_std=jnp.exp(params["params"]["log_std"]).mean())
        return new_params, opt_state, metrics

    replicated, split = PartitionSpec(), PartitionSpec(BATCH_AXIS)
    sharded_iteration = jax.shard_map(
        device_iteration,
        mesh=mesh,
        in_specs=(replicated, replicated, split, split, split),
        out_specs=(replicated, replicated, replicated),
        # Outputs are replicated by construction (pmean'ed gradient and metrics, identical Adam steps);
        # the env's scans carry device-invariant constants that the varying-axes checker would reject.
        check_vma=False,
    )

    def meta_iteration(train_state: TrainState, rng: jax.Array):
        task_rng, pre_rng, post_rng = jax.random.split(rng, 3)
        tasks = task_set.sample(task_rng, "train", config.meta_batch_size)
        n_all = n_families * config.meta_batch_size
        pre_rngs, post_rngs = jax.random.split(pre_rng, n_all), jax.random.split(post_rng, n_all)
        tasks, pre_rngs, post_rngs = jax.tree.map(device_major, (tasks, pre_rngs, post_rngs))
        params, opt_state, metrics = sharded_iteration(train_state.params, train_state.opt_state, tasks, pre_rngs, post_rngs)
        return TrainState(params, opt_state, train_state.rng, train_state.iteration + 1), metrics

    # Train state and keys live replicated on the mesh, so every call sees the same input shardings
    # (one compilation) and every host of a multi-host mesh holds the same theta.
    on_mesh = NamedSharding(mesh, replicated)
    return MetaLearner(
        init=jax.jit(init, out_shardings=on_mesh),
        meta_iteration=jax.jit(meta_iteration, in_shardings=(on_mesh, on_mesh), out_shardings=on_mesh),
        adapt=adapt,
        meta_loss=meta_loss,
        policy=policy,
        env_steps_per_iteration=2 * env.batch_size * n_devices * config.horizon,
    )
