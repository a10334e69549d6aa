"""MAML with PPO inner updates and a PPO or TRPO outer update, fully on device.

One meta-iteration (`MAMLLearner.meta_iteration`, a single jitted function) composes the stages,
each a method that benchmarks and tests can call on its own. With K = `adapt_steps`:

  1. `sample`: `meta_batch_size` train tasks per family from the TaskSet (family-major) and per-task
     noise keys for K + 1 rollouts, laid out in device blocks,
  2. K + 1 rollout phases: phase k rolls out `episodes_per_task` FRESH episodes of every task with
     phi_k (phi_0 = theta, the pre-adaptation data), fits per-task advantages and takes the inner
     update phi_{k+1} = U(phi_k, data_k) (`inner_update`: `ppo_epochs` steps of SGD at `inner_lr`,
     of Meta-SGD's learned step sizes, or of a KL-targeted length); phase K's data is the
     post-adaptation data,
  3. `outer_step` on the post-adaptation surrogate of phi_K(theta) (`meta_loss`), recomputed from the
     stored data of every inner step and differentiated w.r.t. theta through the K inner updates
     (full second order unless `first_order`): "ppo" (`outer_epochs` Adam steps, clipped, stopped
     early at `outer_kl_stop`) or "trpo" (`mjx_maml.trpo`),
  4. the observation statistics are updated with the pre-adaptation observations (used frozen in
     the next iteration), and the diagnostics are computed (`metrics`).

Each inner step's surrogate keeps its data's sampling log-probs as the ratio's denominator, as
ProMP's and garage's MAML do, and is unclipped unless `inner_clip` is set (the `paper` preset's
PPO inner epochs clip it at 0.1).

Scale-out: the meta-batch is split over the devices of a 1-D `jax.sharding.Mesh` (axis
`sharding.BATCH_AXIS`) with `jax.shard_map`: every device gets `meta_batch_size / n_devices` tasks of
every family (so each device's env batch is family-major), theta, the step sizes, Adam's state and
the statistics are replicated, and gradients, Fisher-vector products and metrics are averaged across
devices (`lax.pmean`). Tasks and per-task noise keys are drawn for the whole meta-batch first, so any
device count computes the same meta-iteration. The mesh may span several hosts (`jax.distributed`).
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import optax
from flax import struct
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from envs import layout
from envs.core import BatchEnv
from envs.task_sets import TaskSetLike
from mjx_maml import advantages, losses
from mjx_maml.agents.maml_config import MAMLConfig
from mjx_maml.learner import Adapter, Algorithm, register_algorithm
from mjx_maml.normalization import ObsStats
from mjx_maml.policy import Policy, make_policy
from mjx_maml.rollout import Trajectory, episode_stats, rollout
from mjx_maml.sharding import BATCH_AXIS, device_mesh
from mjx_maml.trpo import trpo_step
from mjx_maml.updates import Update, make_kl_update, make_update, per_parameter_sgd


@struct.dataclass
class TrainState:
    """Everything a checkpoint holds.

    Attributes:
      params: theta, the policy's flax variables.
      inner_lrs: per-parameter inner step sizes like `params` (meta-learned with `learn_inner_lr`;
        with `context_size`, `inner_lr` on the context and 0 elsewhere; else constant at `inner_lr`).
      opt_state: the outer Adam state (of (params, inner_lrs) with `learn_inner_lr`, else of params;
        unused, though kept, under the TRPO outer step).
      obs_stats: the observation statistics the next iteration uses (`normalize_obs`).
      rng: the running PRNGKey; iteration: () int32 meta-iterations done.
    """

    params: Any
    inner_lrs: Any
    opt_state: Any
    obs_stats: ObsStats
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

    def __init__(self, config: MAMLConfig, env: BatchEnv, task_set: TaskSetLike, mesh: Mesh | None = None):
        self.config, self.env, self.task_set = config, env, task_set
        self.mesh = device_mesh(1) if mesh is None else mesh
        self.n_devices = self.mesh.devices.size
        config.envs_per_family(self.n_devices)  # raises if the meta-batch does not divide over the mesh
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
        self.env_steps_per_iteration = config.env_rollouts * env.batch_size * self.n_devices * config.horizon

        # Train state and keys live replicated on the mesh, so every call sees the same input shardings
        # (one compilation) and every host of a multi-host mesh holds the same theta.
        on_mesh = NamedSharding(self.mesh, PartitionSpec())
        self.init = jax.jit(self._init, out_shardings=on_mesh)
        self.meta_iteration = jax.jit(self._meta_iteration, in_shardings=(on_mesh, on_mesh), out_shardings=on_mesh)

    # ------------------------------------------------------------------------------ building blocks
    def _meta_params(self, params: Any, inner_lrs: Any) -> Any:
        """What the outer step optimises: theta, and the step sizes with `learn_inner_lr`."""
        return (params, inner_lrs) if self.config.learn_inner_lr else params

    def _split_meta(self, meta: Any, inner_lrs: Any) -> tuple[Any, Any]:
        return meta if self.config.learn_inner_lr else (meta, inner_lrs)

    def acting_policy(self, obs_stats: ObsStats | None) -> Policy:
        """The policy that acts and learns during an iteration: standardising with the frozen
        statistics under `normalize_obs`, on raw observations otherwise."""
        return self.policy.with_obs_stats(obs_stats if self.config.normalize_obs else None)

    def inner_update(self, policy: Policy, inner_lrs: Any, step_scale: float = 1.0,
                     max_kl: float | None = None) -> tuple[Update, Any]:
        """(one inner update of one task, `params -> opt_state` of it): `ppo_epochs` steps on the
        estimator's surrogate (clipped at `inner_clip`), of SGD at `inner_lr`, Meta-SGD at `inner_lrs`
        or KL-targeted; the SGD step sizes times `step_scale`, each SGD step then shortened to KL
        `max_kl` (None: `inner_max_kl`; 0: no cap) where it would move the policy further (both
        `adapter`'s meta-test ablations)."""
        c = self.config

        def objective(new, old, adv):
            return losses.inner_objective(c.estimator, new, old, adv, c.inner_clip)

        if c.inner_step == "kl":
            return make_kl_update(policy, objective, c.ppo_epochs, c.inner_kl_target), lambda params: ()
        if self.per_parameter_steps:
            optimizer = per_parameter_sgd(jax.tree.map(lambda lr: lr * step_scale, inner_lrs))
        else:
            optimizer = optax.sgd(c.inner_lr * step_scale)
        cap = c.inner_max_kl if max_kl is None else max_kl
        return make_update(policy, optimizer, objective, c.ppo_epochs, cap), optimizer.init

    @property
    def per_parameter_steps(self) -> bool:
        """Whether the inner step uses `inner_lrs` (Meta-SGD's learned ones, or CAVIA's: the context only)."""
        return self.config.learn_inner_lr or self.config.context_size > 0

    def initial_inner_lrs(self, params: Any) -> Any:
        """Per-parameter inner step sizes: `inner_lr` everywhere (Meta-SGD's starting point), or with
        `context_size` `inner_lr` on the context and 0 elsewhere (CAVIA adapts the context alone)."""
        lr = self.config.inner_lr

        def step_size(path, x):
            adapted = not self.config.context_size or str(getattr(path[-1], "key", path[-1])) == "context"
            return jnp.full_like(x, lr if adapted else 0.0)

        return jax.tree_util.tree_map_with_path(step_size, params)

    def _init(self, rng: jax.Array) -> TrainState:
        """Fresh theta, step sizes, Adam state and statistics; the rest of `rng` is the running key."""
        init_rng, rng = jax.random.split(rng)
        params = self.policy.init(init_rng)
        inner_lrs = self.initial_inner_lrs(params)
        opt_state = self.optimizer.init(self._meta_params(params, inner_lrs))
        stats = ObsStats.init(self.env.observation_size)
        return TrainState(params, inner_lrs, opt_state, stats, rng, jnp.zeros((), jnp.int32))

    # ------------------------------------------------------------------------------ the stages
    def sample(self, rng: jax.Array) -> tuple[Any, jax.Array]:
        """(tasks, rollout keys) of one meta-iteration for the whole mesh, in device blocks.

        Tasks (F * meta_batch_size,) are drawn family-major and, for each of the `adapt_steps + 1`
        rollouts, one noise key per task: keys (F * meta_batch_size, adapt_steps + 1, 2). Both are
        laid out as D device blocks, each family-major.
        """
        task_rng, *phase_rngs = jax.random.split(rng, 1 + self.config.env_rollouts)
        tasks = self.task_set.sample(task_rng, "train", self.config.meta_batch_size)
        n_all = self.n_families * self.config.meta_batch_size
        keys = jnp.stack([jax.random.split(key, n_all) for key in phase_rngs], axis=1)
        return layout.device_major((tasks, keys), self.n_families, self.n_devices)

    def rollout(self, params_per_task: Any, tasks: Any, task_rngs: jax.Array, policy: Policy | None = None) -> Trajectory:
        """`episodes_per_task` episodes of each of one device's tasks (N,), each with its own params."""
        policy = self.policy if policy is None else policy
        env_tasks = layout.repeat_episodes(tasks, self.config.episodes_per_task)
        return rollout(self.env, policy.apply, params_per_task, env_tasks, task_rngs, self.config.horizon)

    def training_reward(self, reward: jax.Array, success: jax.Array) -> jax.Array:
        """The reward the advantages see: the env's plus `success_bonus` at every successful step."""
        return reward + self.config.success_bonus * success

    def task_advantages(self, obs: jax.Array, reward: jax.Array, success: jax.Array) -> jax.Array:
        """(E, T) normalised advantages of one task's episodes (obs (E, T, O), reward and success
        (E, T)) under the config's baseline, gamma, lambda and success bonus."""
        c = self.config
        return advantages.task_advantages(obs, self.training_reward(reward, success), c.gamma, c.gae_lambda, c.baseline,
                                          c.baseline_ridge, c.baseline_holdout)

    def advantages(self, traj: Trajectory) -> jax.Array:
        """(N, E, T) normalised advantages of every task's own samples."""
        return jax.vmap(self.task_advantages)(traj.obs, traj.reward, traj.success)

    def adapt(self, theta: Any, inner: Trajectory, inner_adv: jax.Array, inner_lrs: Any = None,
              obs_stats: ObsStats | None = None) -> Any:
        """phi_K(theta) of every task (N,) from the stored data of its K inner steps.

        Args:
          theta: the meta-params (no task axis).
          inner: Trajectory (K, N, E, T, ...): the data step k was fitted on; inner_adv (K, N, E, T).
          inner_lrs: the per-parameter step sizes (`learn_inner_lr` or `context_size`; default:
            `initial_inner_lrs`);
            obs_stats: the frozen statistics (`normalize_obs`).
        """
        if inner_lrs is None and self.per_parameter_steps:
            inner_lrs = self.initial_inner_lrs(theta)
        update, init_opt = self.inner_update(self.acting_policy(obs_stats), inner_lrs)

        def adapt_one(traj, adv):
            def step(carry, data):
                return update(*carry, *data), None

            phi, _ = jax.lax.scan(step, (theta, init_opt(theta)), (traj, adv))[0]
            if self.config.first_order:
                phi = jax.tree.map(lambda t, p: t + jax.lax.stop_gradient(p - t), theta, phi)
            return phi

        return jax.vmap(adapt_one, in_axes=(1, 1))(inner, inner_adv)

    def post_objective(self, phi: Any, post: Trajectory, post_adv: jax.Array, policy: Policy, clip: float | None) -> jax.Array:
        """Mean over tasks of the outer surrogate of per-task `phi` on their post-adaptation data
        (PPO's clipped surrogate, or the plain likelihood-ratio surrogate for `clip` None)."""
        logp = jax.vmap(policy.log_prob)(phi, post.obs, post.action)
        if clip is None:
            return jax.vmap(losses.surrogate)(logp, post.logp, post_adv).mean()
        return jax.vmap(losses.outer_objective, in_axes=(0, 0, 0, None))(logp, post.logp, post_adv, clip).mean()

    def meta_loss_and_phi(self, theta: Any, inner: Trajectory, inner_adv: jax.Array, post: Trajectory,
                          post_adv: jax.Array, inner_lrs: Any = None, obs_stats: ObsStats | None = None) -> tuple[jax.Array, Any]:
        """(the outer step's loss, phi): minus the mean over tasks of the outer surrogate of
        phi_i(theta) on post_i (inner data (K, N, ...) as in `adapt`): PPO's clipped surrogate under
        the "ppo" outer step, the plain likelihood-ratio surrogate under "trpo"."""
        phi = self.adapt(theta, inner, inner_adv, inner_lrs, obs_stats)
        clip = None if self.config.outer_step == "trpo" else self.config.clip
        return -self.post_objective(phi, post, post_adv, self.acting_policy(obs_stats), clip), phi

    def meta_loss(self, *args, **kwargs) -> jax.Array:
        """The outer step's loss alone (`meta_loss_and_phi`'s arguments)."""
        return self.meta_loss_and_phi(*args, **kwargs)[0]

    def outer_step(self, params, inner_lrs, opt_state, inner, inner_adv, post, post_adv, obs_stats=None,
                   axis_name: str | None = None):
        """The meta-update of theta (and the step sizes with `learn_inner_lr`) on `meta_loss`.

        Returns:
          (params, inner_lrs, opt_state, info) with info's scalars `outer_loss` (before the step),
          `grad_norm` (of the first meta-gradient) and `outer_steps` (Adam steps taken, or 1 / 0 for
          an accepted / rejected TRPO step); with "trpo" also `outer_trpo_kl` (the accepted step's
          KL of the adapted policies, the constrained one: at most `outer_max_kl`, 0 if rejected) and
          `outer_trpo_fraction` (the line search's accepted share of the full step),
          `outer_trpo_rejected_kl` / `outer_trpo_rejected_loss` (the backtracking steps that exceeded the
          KL bound / kept it but did not decrease the loss: which of the two shrank the step); averaged
          over `axis_name` if given.
        """
        c = self.config
        mean = (lambda x: jax.lax.pmean(x, axis_name)) if axis_name is not None else (lambda x: x)
        policy = self.acting_policy(obs_stats)

        def loss_and_phi(meta):
            theta, lrs = self._split_meta(meta, inner_lrs)
            return self.meta_loss_and_phi(theta, inner, inner_adv, post, post_adv, lrs, obs_stats)

        def task_kl(phi_old, phi):
            return jax.vmap(policy.kl)(phi_old, phi, post.obs).mean()

        meta = self._meta_params(params, inner_lrs)
        if c.outer_step == "trpo":
            phi_old = jax.lax.stop_gradient(loss_and_phi(meta)[1])
            meta, info = trpo_step(
                lambda m: loss_and_phi(m)[0],
                lambda m: task_kl(phi_old, loss_and_phi(m)[1]),
                meta, c.outer_max_kl, c.cg_iters, c.cg_damping, c.line_search_steps, c.line_search_ratio, axis_name,
            )
            params, inner_lrs = self._split_meta(meta, inner_lrs)
            return params, inner_lrs, opt_state, {
                "outer_loss": info.loss_before, "grad_norm": info.grad_norm, "outer_steps": info.accepted.astype(jnp.float32),
                "outer_trpo_kl": info.kl, "outer_trpo_fraction": info.step_fraction,
                "outer_trpo_rejected_kl": info.rejected_by_kl.astype(jnp.float32),
                "outer_trpo_rejected_loss": info.rejected_by_loss.astype(jnp.float32),
            }

        phi_start = jax.lax.stop_gradient(loss_and_phi(meta)[1]) if c.outer_kl_stop > 0 else None

        def epoch(carry, _):
            meta, opt_state, stopped, taken = carry
            (loss, phi), grads = jax.value_and_grad(loss_and_phi, has_aux=True)(meta)
            loss, grads = mean((loss, grads))
            if phi_start is not None:
                stopped = stopped | (mean(task_kl(phi_start, phi)) > c.outer_kl_stop)
            updates, new_opt_state = self.optimizer.update(grads, opt_state, meta)
            keep = lambda old, new: jax.tree.map(lambda a, b: jnp.where(stopped, a, b), old, new)  # noqa: E731
            meta, opt_state = keep(meta, optax.apply_updates(meta, updates)), keep(opt_state, new_opt_state)
            return (meta, opt_state, stopped, taken + (~stopped).astype(jnp.float32)), (loss, optax.tree.norm(grads))

        start = (meta, opt_state, jnp.zeros((), bool), jnp.zeros((), jnp.float32))
        (meta, opt_state, _, taken), (loss, grad_norm) = jax.lax.scan(epoch, start, None, length=c.outer_epochs)
        params, inner_lrs = self._split_meta(meta, inner_lrs)
        return params, inner_lrs, opt_state, {"outer_loss": loss[0], "grad_norm": grad_norm[0], "outer_steps": taken}

    def diagnostics(self, theta, new_theta, pre, pre_adv, phi, post, obs_stats) -> dict[str, jax.Array]:
        """One device's per-task diagnostics of an iteration (averaged over devices by the caller).

        `inner_kl` (N,): KL(pi_theta || pi_phi_K) on each task's pre-adaptation observations;
        `outer_kl`: KL(pi_theta || pi_theta') of the meta-policy's step on the post-adaptation
        observations; `inner_grad_norm` (N,): the norm of each task's first inner gradient;
        `baseline_ev` / `baseline_ev_heldout` (N,): the baseline's explained variance on the
        pre-adaptation data, in-sample and on held-out episodes (`advantages.baseline_diagnostics`).
        """
        c = self.config
        policy = self.acting_policy(obs_stats)
        inner_kl = jax.vmap(lambda p, obs: policy.kl(theta, p, obs))(phi, pre.obs)
        outer_kl = policy.kl(theta, new_theta, post.obs)

        def inner_grad(traj, adv):
            def loss(p):
                return -losses.inner_objective(c.estimator, policy.log_prob(p, traj.obs, traj.action), traj.logp, adv, c.inner_clip)

            return optax.tree.norm(jax.grad(loss)(theta))

        ev_in, ev_out = jax.vmap(advantages.baseline_diagnostics, in_axes=(0, 0, None, None, None))(
            pre.obs, self.training_reward(pre.reward, pre.success), c.gamma, c.baseline, c.baseline_ridge
        )
        return {"inner_kl": inner_kl, "outer_kl": outer_kl, "inner_grad_norm": jax.vmap(inner_grad)(pre, pre_adv),
                "baseline_ev": ev_in, "baseline_ev_heldout": ev_out}

    def _device_iteration(self, state: TrainState, tasks, keys):
        """One device's share: its tasks' rollouts and adaptation; gradients averaged over devices."""
        c = self.config
        params, inner_lrs, stats = state.params, state.inner_lrs, state.obs_stats
        policy = self.acting_policy(stats)
        update, init_opt = self.inner_update(policy, inner_lrs)
        theta_per_task = jax.tree.map(lambda x: jnp.broadcast_to(x, (self.n_tasks,) + x.shape), params)

        def phase(carry, rngs):
            """Rolls out with per-task params phi_k and takes the inner update to phi_{k+1}."""
            phi, opt = carry
            traj = self.rollout(phi, tasks, rngs, policy)
            adv = self.advantages(traj)
            return jax.vmap(update)(phi, opt, traj, adv), (traj, adv, phi)

        # The K + 1 rollouts are one scan, so the env's step (most of the program) is compiled once;
        # the last phase's inner update is discarded.
        start = (theta_per_task, jax.vmap(init_opt)(theta_per_task))
        _, (trajs, advs, phis) = jax.lax.scan(phase, start, jnp.swapaxes(keys, 0, 1))
        K = c.adapt_steps
        inner, inner_adv = jax.tree.map(lambda x: x[:K], trajs), advs[:K]
        pre = jax.tree.map(lambda x: x[0], trajs)
        post, post_adv = jax.tree.map(lambda x: x[K], trajs), advs[K]
        phi = jax.tree.map(lambda x: x[K], phis)

        new_params, new_lrs, opt_state, info = self.outer_step(
            params, inner_lrs, state.opt_state, inner, inner_adv, post, post_adv, stats, axis_name=BATCH_AXIS
        )
        new_stats = stats.update(pre.obs, BATCH_AXIS) if c.normalize_obs else stats

        diag = self.diagnostics(params, new_params, pre, advs[0], phi, post, stats)
        pre_return, pre_success = episode_stats(pre)
        post_return, post_success = episode_stats(post)
        metrics = {
            "pre_return": pre_return.mean(),
            "post_return": post_return.mean(),
            "pre_success": pre_success.mean(),
            "post_success": post_success.mean(),
            "gap_return": post_return.mean() - pre_return.mean(),
            "gap_success": post_success.mean() - pre_success.mean(),
            "post_success_per_family": post_success.reshape(self.n_families, -1).mean(-1),
            "inner_kl": diag["inner_kl"].mean(),
            "outer_kl": diag["outer_kl"],
            "inner_grad_norm": diag["inner_grad_norm"].mean(),
            "baseline_ev": diag["baseline_ev"].mean(),
            "baseline_ev_heldout": diag["baseline_ev_heldout"].mean(),
        }
        metrics = jax.lax.pmean(metrics, BATCH_AXIS)
        metrics.update(
            info,
            inner_kl_max=jax.lax.pmax(diag["inner_kl"].max(), BATCH_AXIS),
            policy_std=jnp.exp(params["params"]["log_std"]).mean(),
            inner_lr=self._mean_step_size(inner_lrs),
        )
        new_state = state.replace(params=new_params, inner_lrs=new_lrs, opt_state=opt_state, obs_stats=new_stats)
        return new_state, metrics

    @staticmethod
    def _mean_step_size(inner_lrs: Any) -> jax.Array:
        """The mean inner step size over the adapted entries (CAVIA's zeros on theta left out)."""
        flat = jnp.concatenate([x.reshape(-1) for x in jax.tree.leaves(inner_lrs)])
        return flat.sum() / jnp.maximum(jnp.count_nonzero(flat), 1)

    def _meta_iteration(self, train_state: TrainState, rng: jax.Array):
        replicated, split = PartitionSpec(), PartitionSpec(BATCH_AXIS)
        sharded_iteration = jax.shard_map(
            self._device_iteration,
            mesh=self.mesh,
            in_specs=(replicated, split, split),
            out_specs=(replicated, replicated),
            # Outputs are replicated by construction (pmean'ed gradients and metrics, identical
            # optimiser steps); the env's scans carry device-invariant constants that the
            # varying-axes checker would reject.
            check_vma=False,
        )
        tasks, keys = self.sample(rng)
        state, metrics = sharded_iteration(train_state, tasks, keys)
        return state.replace(iteration=train_state.iteration + 1), metrics

    # ------------------------------------------------------------------------------ MetaLearner
    def state_template(self) -> TrainState:
        """A TrainState of the right structure, shapes, dtypes and shardings (to restore checkpoints into)."""
        return self.init(jax.random.PRNGKey(0))

    def adapter(self, state: TrainState, step_scale: float = 1.0, max_kl: float | None = None) -> Adapter:
        """Adaptation to a new task: one fresh-data inner update per step, with the run's step sizes
        and KL cap (or, a meta-test ablation of the step's length, the sizes times `step_scale` and
        each step capped at KL `max_kl`, 0: uncapped) and observation statistics (the policy is
        standardised by them for a from-scratch baseline too).

        Raises:
          ValueError: for a `step_scale` other than 1 or a `max_kl` with the KL-sized inner step,
            which sets its length itself.
        """
        if self.config.inner_step == "kl" and (step_scale != 1.0 or max_kl is not None):
            asked = f"step_scale {step_scale}" if step_scale != 1.0 else f"max_kl {max_kl}"
            raise ValueError(f"{asked}: the run's inner_step 'kl' sizes each step to its KL target (inner_kl_target "
                             f"{self.config.inner_kl_target}); only 'sgd' steps can be scaled or capped")
        policy = self.acting_policy(state.obs_stats)
        update, init_opt = self.inner_update(policy, state.inner_lrs, step_scale, max_kl)
        return Adapter(policy, state.params, init_opt, update, self.task_advantages)


register_algorithm("maml", Algorithm(MAMLConfig, MAMLLearner, "MAML-PPO: PPO-surrogate inner steps, a TRPO or PPO outer step through them (second order unless first_order)"))
