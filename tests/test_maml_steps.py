"""The building blocks of the adapting MAML-PPO: the KL-targeted inner step, the TRPO outer step,
observation statistics (and their survival of checkpoint / resume), and the per-iteration diagnostics."""

from __future__ import annotations

import dataclasses
import json
import struct as pystruct

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest
from jax.flatten_util import ravel_pytree

from mjx_maml import losses
from mjx_maml.agents.maml import MAMLConfig
from mjx_maml.normalization import ObsStats
from mjx_maml.policy import GaussianMLP, Policy
from mjx_maml.rollout import Trajectory
from mjx_maml.train import TrainConfig, train
from mjx_maml.trpo import conjugate_gradient, trpo_step
from mjx_maml.updates import make_kl_update, make_update
from tests import pointmass  # noqa: F401  (registers the task set "test:pointmass")


def toy_task(seed=0, episodes=3, horizon=20):
    """A small policy and one task's fixed (E, T) samples drawn from it, with random advantages."""
    policy = Policy(GaussianMLP(4, (16,)), 39)
    k = jax.random.split(jax.random.PRNGKey(seed), 4)
    params = policy.init(k[0])
    obs = jax.random.normal(k[1], (episodes, horizon, 39))
    mean, log_std = policy.apply(params, obs)
    action = mean + jnp.exp(log_std) * jax.random.normal(k[2], mean.shape)
    traj = Trajectory(obs, action, policy.log_prob(params, obs, action), jnp.zeros(obs.shape[:2]), jnp.zeros(obs.shape[:2]))
    adv = jax.random.normal(k[3], obs.shape[:2])
    return policy, params, traj, adv


@pytest.mark.parametrize("target", [0.003, 0.03, 0.3])
def test_kl_targeted_inner_step_hits_its_target(target):
    policy, params, traj, adv = toy_task()
    objective = lambda new, old, a: losses.inner_objective("lvc", new, old, a, 0.2)  # noqa: E731
    update = jax.jit(make_kl_update(policy, objective, 1, target))
    phi, _ = update(params, (), traj, adv)
    kl = float(policy.kl(params, phi, traj.obs))
    assert kl == pytest.approx(target, rel=0.05)
    # and it moved uphill on the surrogate
    assert float(objective(policy.log_prob(phi, traj.obs, traj.action), traj.logp, adv)) > float(
        objective(traj.logp, traj.logp, adv))


def test_the_capped_sgd_step_is_shortened_to_its_kl_cap_and_only_where_it_exceeds_it():
    """`make_update(..., max_kl)` (the inner step under `inner_max_kl`): a step whose KL exceeds the cap
    moves the policy by the cap, along the same direction; one below it is the plain SGD step."""
    policy, params, traj, adv = toy_task()
    objective = lambda new, old, a: losses.inner_objective("lvc", new, old, a, 0.0)  # noqa: E731
    sgd = optax.sgd(1.0)
    full = jax.jit(make_update(policy, sgd, objective, 1))(params, sgd.init(params), traj, adv)[0]
    full_kl = float(policy.kl(params, full, traj.obs))
    for cap in (full_kl / 10, full_kl * 10):
        capped = jax.jit(make_update(policy, sgd, objective, 1, max_kl=cap))(params, sgd.init(params), traj, adv)[0]
        step, full_step = (ravel_pytree(p)[0] - ravel_pytree(params)[0] for p in (capped, full))
        if cap < full_kl:
            assert float(policy.kl(params, capped, traj.obs)) == pytest.approx(cap, rel=0.05)
            fraction = float(jnp.linalg.norm(step) / jnp.linalg.norm(full_step))
            assert 0.05 < fraction < 0.9
            np.testing.assert_allclose(step, fraction * full_step, rtol=1e-4, atol=1e-7)
        else:
            np.testing.assert_allclose(step, full_step, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("context_size", [0, 3])
def test_adapter_step_scale_scales_the_sgd_step(context_size):
    """`adapter(state, step_scale)` (evaluate's --inner-lr-scale): one SGD inner step of MAML, and of
    CAVIA (per-parameter step sizes on the context), moves theta `step_scale` times as far;
    `adapter(state, max_kl)` (--inner-max-kl) shortens it to that KL; the KL-sized step, which sets
    its own length, refuses both."""
    import envs
    from mjx_maml.agents.maml import MAMLLearner

    config = MAMLConfig(meta_batch_size=1, episodes_per_task=3, horizon=20, hidden_sizes=(16,), context_size=context_size,
                        inner_lr=0.5)
    task_set = envs.task_sets.get("test:pointmass", 0)
    learner = MAMLLearner(config, task_set.make_env(("reach",), config.envs_per_family(1)), task_set)
    state = learner.init(jax.random.PRNGKey(0))
    obs = jax.random.normal(jax.random.PRNGKey(1), (3, 20, 39))
    action = jax.random.normal(jax.random.PRNGKey(2), (3, 20, 4))
    adv = jax.random.normal(jax.random.PRNGKey(3), (3, 20))
    moved = []
    for scale in (1.0, 2.5):
        adapter = learner.adapter(state, step_scale=scale)
        logp = adapter.policy.log_prob(adapter.params, obs, action)
        traj = Trajectory(obs, action, logp, jnp.zeros((3, 20)), jnp.zeros((3, 20)))
        phi, _ = adapter.update(adapter.params, adapter.init_opt_state(adapter.params), traj, adv)
        moved.append(ravel_pytree(phi)[0] - ravel_pytree(adapter.params)[0])
    assert float(jnp.abs(moved[0]).max()) > 0
    np.testing.assert_allclose(moved[1], 2.5 * moved[0], rtol=1e-4, atol=1e-7)
    if context_size:  # the context's step moves the policy too little for a cap to measure in float32
        return
    # max_kl (evaluate's --inner-max-kl) caps the same step at a KL below its own
    adapter = learner.adapter(state)
    logp = adapter.policy.log_prob(adapter.params, obs, action)
    traj = Trajectory(obs, action, logp, jnp.zeros((3, 20)), jnp.zeros((3, 20)))
    full = adapter.update(adapter.params, adapter.init_opt_state(adapter.params), traj, adv)[0]
    cap = float(adapter.policy.kl(adapter.params, full, obs)) / 4
    capped = learner.adapter(state, max_kl=cap)
    phi = capped.update(capped.params, capped.init_opt_state(capped.params), traj, adv)[0]
    assert float(capped.policy.kl(capped.params, phi, obs)) == pytest.approx(cap, rel=0.05)
    kl_learner = MAMLLearner(dataclasses.replace(config, context_size=0, inner_step="kl"), learner.env, task_set)
    with pytest.raises(ValueError, match="step_scale 2.0: the run's inner_step 'kl' sizes each step"):
        kl_learner.adapter(kl_learner.init(jax.random.PRNGKey(0)), step_scale=2.0)
    with pytest.raises(ValueError, match="max_kl 0.1: the run's inner_step 'kl' sizes each step.*scaled or capped"):
        kl_learner.adapter(kl_learner.init(jax.random.PRNGKey(0)), max_kl=0.1)


def test_conjugate_gradient_solves_an_spd_system():
    a = jax.random.normal(jax.random.PRNGKey(0), (12, 12))
    matrix = a @ a.T + 12 * jnp.eye(12)
    b = jax.random.normal(jax.random.PRNGKey(1), (12,))
    x = conjugate_gradient(lambda v: matrix @ v, b, 12)
    np.testing.assert_allclose(matrix @ x, b, rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("max_kl", [1e-3, 1e-2])
def test_trpo_step_decreases_the_surrogate_within_its_kl_bound(max_kl):
    policy, params, traj, adv = toy_task(seed=1)

    def loss(p):
        return -losses.surrogate(policy.log_prob(p, traj.obs, traj.action), traj.logp, adv)

    def kl(p):
        return policy.kl(params, p, traj.obs)

    new, info = jax.jit(lambda p: trpo_step(loss, kl, p, max_kl, 10, 1e-5, 15, 0.8))(params)
    assert bool(info.accepted)
    assert float(loss(new)) < float(loss(params)) - 1e-4
    assert 0 < float(kl(new)) <= max_kl
    assert float(info.kl) == pytest.approx(float(kl(new)), rel=1e-4)
    # a natural-gradient step uses most of the trust region (the quadratic model is good at this size)
    assert float(kl(new)) > 0.3 * max_kl


def test_trpo_step_is_rejected_when_no_step_satisfies_the_bound():
    """If every backtracked step violates the KL bound, the params stay as they were."""
    policy, params, traj, adv = toy_task(seed=2)

    def loss(p):
        return -losses.surrogate(policy.log_prob(p, traj.obs, traj.action), traj.logp, adv)

    def kl_plus_offset(p):  # the true KL, plus a constant that no step can bring under the bound
        return policy.kl(params, p, traj.obs) + 1.0

    new, info = trpo_step(loss, kl_plus_offset, params, 1e-2, 10, 1e-5, 5, 0.5)
    assert not bool(info.accepted) and float(info.step_fraction) == 0.0
    assert int(info.rejected_by_kl) == 5 and int(info.rejected_by_loss) == 0  # every tried step, and for its KL
    assert all(np.array_equal(a, b) for a, b in zip(jax.tree.leaves(new), jax.tree.leaves(params)))


def test_trpo_step_counts_the_steps_that_do_not_lower_the_loss():
    """Within the KL bound but with a loss that rises at every tried step size, each is rejected for its loss."""
    policy, params, traj, adv = toy_task(seed=2)
    flat0 = ravel_pytree(params)[0]

    def loss(p):  # the surrogate's descent direction, under a penalty steep enough to undo every tried step
        return (-losses.surrogate(policy.log_prob(p, traj.obs, traj.action), traj.logp, adv)
                + 1e6 * jnp.sum((ravel_pytree(p)[0] - flat0) ** 2))

    new, info = trpo_step(loss, lambda p: policy.kl(params, p, traj.obs), params, 1e-2, 10, 1e-5, 4, 0.5)
    assert not bool(info.accepted)
    assert int(info.rejected_by_loss) == 4 and int(info.rejected_by_kl) == 0


def test_obs_stats_merge_batches_exactly_like_one_pass():
    x = np.random.default_rng(0).normal(3.0, 2.0, (7, 5, 39)).astype(np.float32)
    stats = ObsStats.init(39)
    for chunk in np.split(x, [2, 3]):
        stats = stats.update(jnp.asarray(chunk))
    flat = x.reshape(-1, 39).astype(np.float64)
    np.testing.assert_allclose(stats.mean, flat.mean(0), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(stats.var, flat.var(0), rtol=1e-4, atol=1e-5)
    assert float(stats.count) == 35
    z = np.asarray(stats.normalize(jnp.asarray(x)))
    np.testing.assert_allclose(z.reshape(-1, 39).mean(0), 0.0, atol=1e-4)
    # before any data the transform is the identity
    np.testing.assert_array_equal(ObsStats.init(39).normalize(jnp.asarray(x)), x)


TINY = MAMLConfig(meta_batch_size=2, episodes_per_task=2, horizon=6, hidden_sizes=(4,), normalize_obs=True,
                  inner_lr=0.1, ppo_epochs=1, output_init_scale=0.01)


def restored(out):
    from mjx_maml.runs import load_run

    return load_run(out).state


def test_normalisation_statistics_survive_checkpoint_and_resume_bit_for_bit(tmp_path):
    whole = TrainConfig(task_set="test:pointmass", iterations=4, checkpoint_every=2, out_dir=tmp_path / "whole", maml=TINY, cpu_devices=1)
    train(whole)
    half = dataclasses.replace(whole, out_dir=tmp_path / "half", iterations=2)
    train(half)
    train(dataclasses.replace(half, iterations=4, resume=True))
    a, b = restored(tmp_path / "whole"), restored(tmp_path / "half")
    assert int(a.iteration) == int(b.iteration) == 4
    assert float(a.obs_stats.count) == 4 * 2 * 2 * 6  # 4 iterations x 2 tasks x 2 episodes x 6 steps
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    # the statistics are those of the observations: the point mass's hand x,y,z move, the padding does not
    assert np.all(np.asarray(a.obs_stats.var)[3:36] == 0) and np.all(np.asarray(a.obs_stats.var)[:3] > 0)


DIAGNOSTICS = ("inner_kl", "inner_kl_max", "outer_kl", "gap_return", "gap_success", "baseline_ev", "baseline_ev_heldout",
               "grad_norm", "inner_grad_norm", "outer_steps")


def tensorboard_tags(directory) -> set[str]:
    """Scalar tags in the TFRecord event files of `directory` (TensorBoard's on-disk format)."""
    from tensorboardX.proto.event_pb2 import Event

    tags = set()
    for path in directory.glob("events.out.tfevents.*"):
        data = path.read_bytes()
        offset = 0
        while offset < len(data):
            (length,) = pystruct.unpack("<Q", data[offset : offset + 8])
            event = Event.FromString(data[offset + 12 : offset + 12 + length])
            tags |= {v.tag for v in event.summary.value}
            offset += 12 + length + 4
    return tags


@pytest.mark.parametrize("outer_step", ["ppo", "trpo"])
def test_diagnostics_are_logged_every_iteration(tmp_path, outer_step):
    config = TrainConfig(task_set="test:pointmass", iterations=2, out_dir=tmp_path / "run", cpu_devices=1,
                         maml=dataclasses.replace(TINY, outer_step=outer_step))
    train(config)
    lines = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert len(lines) == 2
    for line in lines:
        missing = [k for k in DIAGNOSTICS if k not in line]
        assert not missing, missing
        assert all(np.isfinite(line[k]) for k in DIAGNOSTICS)
        assert line["gap_return"] == pytest.approx(line["post_return"] - line["pre_return"], rel=1e-5, abs=1e-4)
        assert 0 <= line["inner_kl"] <= line["inner_kl_max"]
        if outer_step == "trpo":  # the constrained KL (the adapted policies') within its bound, and the share taken
            assert 0 <= line["outer_trpo_kl"] <= config.maml.outer_max_kl * (1 + 1e-5)
            assert 0 <= line["outer_trpo_fraction"] <= 1
            assert (line["outer_trpo_kl"] > 0) == (line["outer_steps"] == 1.0)
            rejected = line["outer_trpo_rejected_kl"] + line["outer_trpo_rejected_loss"]
            assert rejected + line["outer_steps"] <= config.maml.line_search_steps  # the steps tried
            if line["outer_steps"] == 1.0:  # the accepted step is line_search_ratio ** (steps rejected before it)
                assert line["outer_trpo_fraction"] == pytest.approx(config.maml.line_search_ratio ** rejected, rel=1e-5)
        else:
            assert "outer_trpo_kl" not in line
    assert set(DIAGNOSTICS) <= tensorboard_tags(tmp_path / "run" / "tb")
