"""MAML with PPO inner and outer updates, fully on device.

One meta-iteration (`MAMLLearner.meta_iteration`, a single jitted function) composes the stages,
each a method that benchmarks and tests can call on its own:

  1. `sample`: `meta_batch_size` train tasks per family from the TaskSet (family-major) and per-task
     noise keys, laid out in device blocks,
  2. `rollout`: `episodes_per_task` episodes per task with theta (pre-adaptation),
  3. `advantages` per task (linear-baseline GAE), then `adapt`: the inner update
     (`mjx_maml.updates.make_update` with SGD at `inner_lr`, `adapt_steps * ppo_epochs` steps,
     differentiable) -> phi_i(theta),
  4. `rollout` of fresh episodes of the same tasks with each phi_i (post-adaptation),
  5. `outer_step`: `outer_epochs` Adam steps on the PPO surrogate of the post-adaptation data
     (`meta_loss`), differentiated w.r.t. theta through the inner updates (full second order unless
     `first_order`).

All inner steps reuse the pre-adaptation data, with the sampling log-probs as the ratio's
denominator; each outer epoch recomputes phi(theta) from that stored data.

Scale-out: the meta-batch is split over the devices of a 1-D `jax.sharding.Mesh` (axis
`sharding.BATCH_AXIS`) with `jax.shard_map`: every device gets `meta_batch_size / n_devices` tasks of
every family (so each device's env batch is family-major), theta and Adam's state are replicated, and
the meta-gradient is averaged across devices (`lax.pmean`) before the replicated Adam step. Tasks and
per-task noise keys are drawn for the whole meta-batch first, so any device count computes the same
meta-iteration. The mesh may span several hosts (`jax.distributed`).
"""

from __future__ import annotations

from typing import Any, Protocol

import jax
import jax.numpy as jnp
import optax
from flax import struct
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from envs import layout
from envs.core import BatchEnv
from mjx_maml import advantages, losses
from mjx_maml.agents.maml_config import MAMLConfig
from mjx_maml.learner import Adapter, Algorithm, register_algorithm
from mjx_maml.policy import make_policy
from mjx_maml.rollout import Trajectory, episode_stats, rollout
from mjx_maml.sharding import BATCH_AXIS, device_mesh
from mjx_maml.updates import make_update


class TaskSet(Protocol):
    """What the trainer needs from a task set (`envs.task_sets.TaskSet`)."""

    train_families: tuple[str, ...]

    def sample(self, rng: jax.Array, split: str, tasks_per_family: int) -> Any: ...


@struct.dataclass
class TrainState:
    """Everything a checkpoint holds: theta, Adam's state, the running PRNGKey and the iteration."""

    params: Any
    opt_state: Any
    rng: jax.Array
    iteration: jax.Array


class MAMLLearner:
    """MAML-PPO over one device's batch env; implements `mjx_maml.learner.MetaLearner`.

    Args:
      config: hyper-parameters.
      env: one device's batch env: it steps (meta_batch_size / n_devices) * episodes_per_task envs of
        every family of `task_set.train_families` at once (family-major).
      task_set: where tasks are sampled from.
      mesh: devices the meta-batch is split over (default: the first device alone).

    Raises:
      ValueError: if the meta-batch does not divide over the mesh, the env's batch does not match the
        config, or the horizon exceeds the env's episode length.
    """

    def __init__(self, config: MAMLConfig, env: BatchEnv, task_set: TaskSet, mesh: Mesh | None = None):
        self.config, self.env, self.task_set = config, env, task_set
        self.mesh = device_mesh(1) if mesh is None else mesh
        self.n_devices = self.mesh.devices.size
        if config.meta_batch_size % self.n_devices:
            raise ValueError(
                f"meta_batch_size {config.meta_batch_size} does not divide over {self.n_devices} devices; "
                f"use a multiple of {self.n_devices}"
            )
        self.n_families = len(task_set.train_families)
        self.local_tasks_per_family = config.meta_batch_size // self.n_devices
        self.n_tasks = self.n_families * self.local_tasks_per_family  # per device
        if env.batch_size != self.n_tasks * config.episodes_per_task:
            raise ValueError(
                f"env.batch_size {env.batch_size} != families ({self.n_families}) x meta_batch_size / devices "
                f"({self.local_tasks_per_family}) x episodes_per_task ({config.episodes_per_task})"
            )
        if config.horizon > env.episode_length:
            raise ValueError(f"horizon {config.horizon} exceeds the env's episode_length {env.episode_length}")
        self.policy = make_policy(config, env.observation_size, env.action_size)
        self.optimizer = optax.adam(config.outer_lr)
        self.inner_optimizer = optax.sgd(config.inner_lr)
        inner_objective = lambda new, old, adv: losses.inner_objective(config.estimator, new, old, adv, config.clip)  # noqa: E731
        self._inner_update = make_update(self.policy, self.inner_optimizer, inner_objective, config.ppo_epochs)
        self._inner_sgd = make_update(
            self.policy, self.inner_optimizer, inner_objective, config.adapt_steps * config.ppo_epochs
        )
        self.env_steps_per_iteration = 2 * env.batch_size * self.n_devices * config.horizon

        # Train state and keys live replicated on the mesh, so every call sees the same input shardings
        # (one compilation) and every host of a multi-host mesh holds the same theta.
        on_mesh = NamedSharding(self.mesh, PartitionSpec())
        self.init = jax.jit(self._init, out_shardings=on_mesh)
        self.meta_iteration = jax.jit(self._meta_iteration, in_shardings=(on_mesh, on_mesh), out_shardings=on_mesh)

    # ------------------------------------------------------------------------------ the stages
    def _init(self, rng: jax.Array) -> TrainState:
        """Fresh theta and Adam state; the rest of `rng` is kept as the running key."""
        init_rng, rng = jax.random.split(rng)
        params = self.policy.init(init_rng)
        return TrainState(params, self.optimizer.init(params), rng, jnp.zeros((), jnp.int32))

    def sample(self, rng: jax.Array) -> tuple[Any, jax.Array, jax.Array]:
        """(tasks, pre_rngs, post_rngs) of one meta-iteration for the whole mesh, in device blocks.

        Tasks (F * K,) are drawn family-major and per-task noise keys (F * K,) for the pre- and
        post-adaptation rollouts; all are then laid out as D device blocks, each family-major.
        """
        task_rng, pre_rng, post_rng = jax.random.split(rng, 3)
        tasks = self.task_set.sample(task_rng, "train", self.config.meta_batch_size)
        n_all = self.n_families * self.config.meta_batch_size
        pre_rngs, post_rngs = jax.random.split(pre_rng, n_all), jax.random.split(post_rng, n_all)
        return layout.device_major((tasks, pre_rngs, post_rngs), self.n_families, self.n_devices)

    def rollout(self, params_per_task: Any, tasks: Any, task_rngs: jax.Array) -> Trajectory:
        """`episodes_per_task` episodes of each of one device's tasks (N,), each with its own params."""
        env_tasks = layout.repeat_episodes(tasks, self.config.episodes_per_task)
        return rollout(self.env, self.policy.apply, params_per_task, env_tasks, task_rngs, self.config.horizon)

    def advantages(self, traj: Trajectory) -> jax.Array:
        """(N, E, T) normalised advantages of every task's own samples."""
        c = self.config
        return jax.vmap(advantages.task_advantages, in_axes=(0, 0, None, None, None))(
            traj.obs, traj.reward, c.gamma, c.gae_lambda, c.baseline
        )

    def adapt(self, theta: Any, traj: Trajectory, adv: jax.Array) -> Any:
        """phi_i(theta) of every task (N,) from its (E, T) pre-adaptation samples."""

        def adapt_one(traj, adv):
            phi, _ = self._inner_sgd(theta, self.inner_optimizer.init(theta), traj, adv)
            if self.config.first_order:
                phi = jax.tree.map(lambda t, p: t + jax.lax.stop_gradient(p - t), theta, phi)
            return phi

        return jax.vmap(adapt_one)(traj, adv)

    def meta_loss(self, theta: Any, pre: Trajectory, pre_adv: jax.Array, post: Trajectory, post_adv: jax.Array) -> jax.Array:
        """Minus the mean over tasks of the outer PPO surrogate of phi_i(theta) on post_i."""
        phi = self.adapt(theta, pre, pre_adv)
        logp = jax.vmap(self.policy.log_prob)(phi, post.obs, post.action)
        per_task = jax.vmap(losses.outer_objective, in_axes=(0, 0, 0, None))(logp, post.logp, post_adv, self.config.clip)
        return -per_task.mean()

    def outer_step(self, params, opt_state, pre, pre_adv, post, post_adv, axis_name: str | None = None):
        """`outer_epochs` Adam steps on `meta_loss`; the gradient is averaged over `axis_name` if given.

        Returns:
          (params, opt_state, losses (outer_epochs,), gradient norms (outer_epochs,)).
        """

        def epoch(carry, _):
            params, opt_state = carry
            loss, grads = jax.value_and_grad(self.meta_loss)(params, pre, pre_adv, post, post_adv)
            if axis_name is not None:
                loss, grads = jax.lax.pmean((loss, grads), axis_name)
            updates, opt_state = self.optimizer.update(grads, opt_state, params)
            return (optax.apply_updates(params, updates), opt_state), (loss, optax.tree.norm(grads))

        (params, opt_state), (loss, grad_norm) = jax.lax.scan(
            epoch, (params, opt_state), None, length=self.config.outer_epochs
        )
        return params, opt_state, loss, grad_norm

    def _device_iteration(self, params, opt_state, tasks, pre_rngs, post_rngs):
        """One device's share: its tasks' rollouts and adaptation; the gradient averaged over devices."""
        theta_per_task = jax.tree.map(lambda x: jnp.broadcast_to(x, (self.n_tasks,) + x.shape), params)

        def phase(policy_params, rngs):
            """Rolls out with per-task `policy_params`; the adapted phi of that data is the next phase's."""
            traj = self.rollout(policy_params, tasks, rngs)
            adv = self.advantages(traj)
            return self.adapt(params, traj, adv), (traj, adv)

        # Pre- then post-adaptation as one scan of two phases, so the env's step (most of the
        # program) is compiled once, not twice; the second phase's adaptation is discarded.
        _, (trajs, advs) = jax.lax.scan(phase, theta_per_task, jnp.stack([pre_rngs, post_rngs]))
        pre, post = (jax.tree.map(lambda x, i=i: x[i], trajs) for i in (0, 1))
        new_params, opt_state, loss, grad_norm = self.outer_step(
            params, opt_state, pre, advs[0], post, advs[1], axis_name=BATCH_AXIS
        )
        pre_return, pre_success = episode_stats(pre)
        post_return, post_success = episode_stats(post)
        metrics = {
            "pre_return": pre_return.mean(),
            "post_return": post_return.mean(),
            "pre_success": pre_success.mean(),
            "post_success": post_success.mean(),
            "post_success_per_family": post_success.reshape(self.n_families, -1).mean(-1),
        }
        metrics = jax.lax.pmean(metrics, BATCH_AXIS)
        metrics.update(outer_loss=loss[0], grad_norm=grad_norm[0], policy_std=jnp.exp(params["params"]["log_std"]).mean())
        return new_params, opt_state, metrics

    def _meta_iteration(self, train_state: TrainState, rng: jax.Array):
        replicated, split = PartitionSpec(), PartitionSpec(BATCH_AXIS)
        sharded_iteration = jax.shard_map(
            self._device_iteration,
            mesh=self.mesh,
            in_specs=(replicated, replicated, split, split, split),
            out_specs=(replicated, replicated, replicated),
            # Outputs are replicated by construction (pmean'ed gradient and metrics, identical Adam
            # steps); the env's scans carry device-invariant constants that the varying-axes checker
            # would reject.
            check_vma=False,
        )
        tasks, pre_rngs, post_rngs = self.sample(rng)
        params, opt_state, metrics = sharded_iteration(train_state.params, train_state.opt_state, tasks, pre_rngs, post_rngs)
        return TrainState(params, opt_state, train_state.rng, train_state.iteration + 1), metrics

    # ------------------------------------------------------------------------------ MetaLearner
    def state_template(self) -> TrainState:
        """A TrainState of the right structure, shapes, dtypes and shardings (to restore checkpoints into)."""
        return self.init(jax.random.PRNGKey(0))

    def adapter(self, state: TrainState) -> Adapter:
        """Adaptation to a new task: one fresh-data inner update (`ppo_epochs` SGD steps) per step."""
        c = self.config

        def advantage_fn(obs, reward):
            return advantages.task_advantages(obs, reward, c.gamma, c.gae_lambda, c.baseline)

        return Adapter(self.policy, state.params, self.inner_optimizer.init, self._inner_update, advantage_fn)


register_algorithm("maml", Algorithm(MAMLConfig, MAMLLearner, "MAML-PPO: second-order meta-gradient through PPO inner steps"))
