"""Meta-gradient vs finite differences, and the inner estimators vs their definitions."""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs.task_sets
from envs import layout
from mjx_maml import advantages, losses
from mjx_maml.agents.maml import MAMLConfig, MAMLLearner
from mjx_maml.normalization import ObsStats
from mjx_maml.policy import gaussian_log_prob
from mjx_maml.rollout import rollout
from tests import pointmass  # noqa: F401  (registers the task set "test:pointmass")

sg = jax.lax.stop_gradient


CONFIG = MAMLConfig(
    meta_batch_size=2, episodes_per_task=2, horizon=6, hidden_sizes=(5,), ppo_epochs=2, adapt_steps=1, inner_lr=0.05
)


def learner_for(estimator: str, first_order: bool = False):
    task_set = envs.task_sets.get("test:pointmass", 0)
    env = task_set.make_env(task_set.train_families, 4)
    config = dataclasses.replace(CONFIG, estimator=estimator, first_order=first_order)
    return task_set, env, MAMLLearner(config, env, task_set)


def cast(dtype):
    return lambda tree: jax.tree.map(lambda x: x.astype(dtype) if jnp.issubdtype(x.dtype, jnp.floating) else x, tree)


@functools.cache
def frozen_data():
    """theta0 (float64) and pre-/post-adaptation data rolled out with theta0 and phi_lvc(theta0)."""
    task_set, env, learner = learner_for("lvc")
    f32, f64 = cast(jnp.float32), cast(jnp.float64)
    theta = f64(learner.init(jax.random.PRNGKey(3)).params)
    tasks = task_set.sample(jax.random.PRNGKey(4), "train", 2)
    env_tasks = layout.repeat_episodes(tasks, 2)
    per_task = lambda p: jax.tree.map(lambda x: jnp.broadcast_to(x, (2,) + x.shape), p)

    def adv_of(traj):
        return jax.vmap(advantages.task_advantages, in_axes=(0, 0, None, None, None))(traj.obs, traj.reward, 0.99, 1.0, "linear")

    @jax.jit
    def collect(theta):
        pre = f64(rollout(env, learner.policy.apply, per_task(f32(theta)), env_tasks, jax.random.split(jax.random.PRNGKey(5), 2), 6))
        inner, inner_adv = jax.tree.map(lambda x: x[None], (pre, adv_of(pre)))  # K = 1 inner step's data
        phi = learner.adapt(theta, inner, inner_adv)
        post = f64(rollout(env, learner.policy.apply, f32(phi), env_tasks, jax.random.split(jax.random.PRNGKey(6), 2), 6))
        return inner, inner_adv, post, adv_of(post)

    return theta, collect(theta)


def fixed_problem(estimator: str, first_order: bool = False):
    """A tiny float64 MAML problem with frozen pre- and post-adaptation data.

    The data (and their sampling log-probs) are held fixed, so meta_loss(theta) is a deterministic
    smooth function whose derivative at theta0 is what the trainer's jax.grad must return.
    """
    theta, data = frozen_data()
    learner = learner_for(estimator, first_order)[2]
    return theta, jax.jit(lambda t: learner.meta_loss(t, *data))


def directional_fd(loss, theta, direction, h=1e-5):
    shift = lambda s: jax.tree.map(lambda t, d: t + s * d, theta, direction)
    return (loss(shift(h)) - loss(shift(-h))) / (2 * h)


def random_directions(theta, n, seed=0):
    leaves, treedef = jax.tree.flatten(theta)
    rngs = jax.random.split(jax.random.PRNGKey(seed), n * len(leaves)).reshape(n, len(leaves), -1)
    return [treedef.unflatten([jax.random.normal(k, x.shape, x.dtype) for k, x in zip(ks, leaves)]) for ks in rngs]


def dot(a, b):
    return sum(jnp.vdot(x, y) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)))


@pytest.mark.parametrize("estimator", ["lvc", "naive", "dice"])
def test_meta_gradient_matches_finite_differences(estimator):
    with jax.enable_x64(True):
        theta, loss = fixed_problem(estimator)
        grad = jax.jit(jax.grad(loss))(theta)
        for direction in random_directions(theta, 4):
            analytic, numeric = float(dot(grad, direction)), float(directional_fd(loss, theta, direction))
            assert abs(analytic - numeric) <= 1e-3 * abs(numeric) + 1e-10, (analytic, numeric)


def test_first_order_gradient_differs_from_second_order():
    """first_order drops the inner-update Jacobian: its gradient misses the finite differences of
    the (numerically identical) lvc meta-loss, while lvc's matches them."""
    with jax.enable_x64(True):
        theta, lvc_loss = fixed_problem("lvc")
        _, fo_loss = fixed_problem("lvc", first_order=True)
        assert float(lvc_loss(theta)) == pytest.approx(float(fo_loss(theta)), rel=1e-12)
        fo_grad, so_grad = jax.grad(fo_loss)(theta), jax.grad(lvc_loss)(theta)
        rel_errors = []
        for direction in random_directions(theta, 4, seed=1):
            numeric = float(directional_fd(lvc_loss, theta, direction))
            assert float(dot(so_grad, direction)) == pytest.approx(numeric, rel=1e-3)
            rel_errors.append(abs(float(dot(fo_grad, direction)) - numeric) / abs(numeric))
        assert max(rel_errors) > 1e-2, rel_errors


# --- the inner estimators on a tiny linear-Gaussian policy -------------------------------------


def tiny_problem(seed=0, episodes=2, horizon=3):
    """Params (8,): a 1-d obs -> 2-d action linear mean (4) and a log-std (2); plus fixed data."""
    k = jax.random.split(jax.random.PRNGKey(seed), 4)
    theta = 0.3 * jax.random.normal(k[0], (8,))
    obs = jax.random.normal(k[1], (episodes, horizon, 1))
    action = jax.random.normal(k[2], (episodes, horizon, 2))
    adv = jax.random.normal(k[3], (episodes, horizon))

    def logp(params):
        mean = obs * params[0:2] + params[2:4]
        return gaussian_log_prob(mean, params[4:6] + 0.1 * params[6:8], action)

    return theta, logp, adv


@pytest.mark.parametrize("estimator", losses.ESTIMATORS)
def test_inner_first_gradient_is_the_policy_gradient(estimator):
    theta, logp, adv = tiny_problem()
    inner = lambda phi: losses.inner_objective(estimator, logp(phi), sg(logp(theta)), adv, 0.1)
    policy_gradient = jax.jit(jax.grad(lambda phi: jnp.mean(logp(phi) * adv)))(theta)
    np.testing.assert_allclose(jax.jit(jax.grad(inner))(theta), policy_gradient, rtol=1e-5, atol=1e-7)


def test_inner_hessians_lvc_has_score_outer_product_naive_does_not():
    theta, logp, adv = tiny_problem()
    logp_theta = sg(logp(theta))
    scores = jax.jit(jax.jacrev(logp))(theta)  # (E, T, P)
    hessians = jax.jit(jax.hessian(logp))(theta)  # (E, T, P, P)
    a = adv[..., None, None]
    lvc_expected = jnp.mean(a * (hessians + scores[..., :, None] * scores[..., None, :]), axis=(0, 1))
    naive_expected = jnp.mean(a * hessians, axis=(0, 1))
    hessian = lambda estimator: jax.jit(jax.hessian(lambda p: losses.inner_objective(estimator, logp(p), logp_theta, adv, 0.1)))
    lvc, naive = hessian("lvc")(theta), hessian("naive")(theta)
    np.testing.assert_allclose(lvc, lvc_expected, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(naive, naive_expected, rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("estimator", ["lvc", "naive"])
def test_the_inner_clip_changes_the_inner_objective_only_away_from_theta(estimator):
    """At theta (ratio 1) the clipped and unclipped (`clip` 0) inner objectives have the same value,
    gradient and Hessian, so one inner step and its meta-gradient at theta do not depend on the clip;
    away from theta the unclipped one is the plain likelihood-ratio surrogate and the clipped one differs."""
    theta, logp, adv = tiny_problem()
    logp_theta = sg(logp(theta))
    ratio = {"lvc": lambda p: jnp.exp(logp(p) - logp_theta), "naive": lambda p: 1.0 + logp(p) - logp_theta}[estimator]
    objective = lambda clip: lambda p: losses.inner_objective(estimator, logp(p), logp_theta, adv, clip)  # noqa: E731
    for derivative in (lambda f: f, jax.grad, jax.hessian):
        np.testing.assert_allclose(jax.jit(derivative(objective(0.0)))(theta), jax.jit(derivative(objective(0.1)))(theta),
                                   rtol=1e-6, atol=1e-8)
    away = theta + 0.5
    assert float(jnp.abs(ratio(away) - 1.0).max()) > 0.1  # some samples outside the clip range
    np.testing.assert_allclose(objective(0.0)(away), jnp.mean(ratio(away) * adv), rtol=1e-6)
    assert abs(float(objective(0.0)(away) - objective(0.1)(away))) > 1e-3


def magic(x):
    """DiCE's magic box: value 1, derivatives of exp(x)."""
    return jnp.exp(x - sg(x))


def loaded_dice_reference(logp, adv):
    """Loaded DiCE written out with loops: mean_e sum_t (magic(sum_{<=t} logp) - magic(sum_{<t} logp)) A_t / T."""
    episodes, horizon = adv.shape
    total = 0.0
    for e in range(episodes):
        for t in range(horizon):
            total += (magic(jnp.sum(logp[e, : t + 1])) - magic(jnp.sum(logp[e, :t]))) * adv[e, t]
    return total / (episodes * horizon)


def test_dice_value_gradient_hessian_match_definition_at_theta():
    theta, logp, adv = tiny_problem()
    ours = lambda phi: losses.dice_objective(logp(phi), sg(logp(theta)), adv)
    ref = lambda phi: loaded_dice_reference(logp(phi), adv)
    for transform in (lambda f: f, jax.grad, jax.hessian):
        np.testing.assert_allclose(jax.jit(transform(ours))(theta), jax.jit(transform(ref))(theta), rtol=1e-4, atol=1e-6)


def test_dice_value_away_from_theta_is_importance_weighted():
    """With phi != theta the weights are products of per-step likelihood ratios p_phi / p_theta."""
    theta, logp, adv = tiny_problem(seed=1)
    phi = theta + 0.05 * jnp.arange(8.0)
    ratio = jnp.exp(logp(phi) - logp(theta))
    prefix = jnp.cumprod(ratio, axis=1)
    prev = jnp.concatenate([jnp.ones((adv.shape[0], 1)), prefix[:, :-1]], axis=1)
    expected = jnp.mean((prefix - prev) * adv)
    assert float(losses.dice_objective(logp(phi), logp(theta), adv)) == pytest.approx(float(expected), rel=1e-5)


@pytest.mark.parametrize(
    "changes",
    [{"inner_step": "kl", "inner_kl_target": 0.02}, {"inner_max_kl": 1e-4}, {"adapt_steps": 2}, {"normalize_obs": True},
     {"outer_step": "ppo"}],
    ids=["kl-inner-step", "kl-capped-inner-step", "two-inner-steps", "normalised-obs", "clipped-outer-surrogate"],
)
def test_meta_gradient_matches_finite_differences_for_the_inner_step_variants(changes):
    """Second order through a KL-targeted step (its length depends on theta), through SGD steps shortened
    to a KL cap (the cap engages: `test_maml_steps`), through two inner steps
    (each on its own data), through the observation standardisation (fixed statistics), and of the
    "ppo" outer step's clipped surrogate (the others: TRPO's plain surrogate, the default)."""
    with jax.enable_x64(True):
        theta, (inner, inner_adv, post, post_adv) = frozen_data()
        task_set = envs.task_sets.get("test:pointmass", 0)
        config = dataclasses.replace(CONFIG, **changes)
        learner = MAMLLearner(config, task_set.make_env(task_set.train_families, 4), task_set)
        if config.adapt_steps == 2:  # the second step fitted on other (here: the post-adaptation) data
            inner, inner_adv = jax.tree.map(lambda a, b: jnp.concatenate([a, b[None]]), (inner, inner_adv), (post, post_adv))
        stats = None
        if changes.get("normalize_obs"):  # the other variants on raw observations, as their data was sampled
            stats = ObsStats.init(39).update(post.obs)
            stats = jax.tree.map(lambda x: x.astype(jnp.float64), stats)
        loss = jax.jit(lambda t: learner.meta_loss(t, inner, inner_adv, post, post_adv, obs_stats=stats))
        grad = jax.jit(jax.grad(loss))(theta)
        for direction in random_directions(theta, 3, seed=2):
            analytic, numeric = float(dot(grad, direction)), float(directional_fd(loss, theta, direction))
            assert abs(analytic - numeric) <= 1e-3 * abs(numeric) + 1e-10, (changes, analytic, numeric)


def test_meta_gradient_reaches_learned_inner_step_sizes():
    """Meta-SGD: the meta-gradient w.r.t. the per-parameter step sizes matches finite differences."""
    with jax.enable_x64(True):
        theta, data = frozen_data()
        task_set = envs.task_sets.get("test:pointmass", 0)
        learner = MAMLLearner(dataclasses.replace(CONFIG, learn_inner_lr=True), task_set.make_env(("reach",), 4), task_set)
        lrs0 = jax.tree.map(lambda x: jnp.full_like(x, CONFIG.inner_lr), theta)
        loss = jax.jit(lambda lrs: learner.meta_loss(theta, *data, inner_lrs=lrs))
        grad = jax.jit(jax.grad(loss))(lrs0)
        assert float(dot(grad, grad)) > 0
        for direction in random_directions(lrs0, 3, seed=3):
            direction = jax.tree.map(lambda d: 1e-3 * d, direction)
            analytic, numeric = float(dot(grad, direction)), float(directional_fd(loss, lrs0, direction))
            assert abs(analytic - numeric) <= 1e-3 * abs(numeric) + 1e-12, (analytic, numeric)


def test_cavia_context_is_all_the_inner_step_moves_and_the_meta_gradient_matches_finite_differences():
    """`context_size` (CAVIA): phi differs from theta in the context only, the context starts at 0,
    and the meta-gradient through the context-only step matches finite differences."""
    with jax.enable_x64(True):
        task_set = envs.task_sets.get("test:pointmass", 0)
        env = task_set.make_env(task_set.train_families, 4)
        learner = MAMLLearner(dataclasses.replace(CONFIG, context_size=3, inner_lr=1.0), env, task_set)
        theta = cast(jnp.float64)(learner.init(jax.random.PRNGKey(3)).params)
        assert theta["params"]["context"].shape == (3,) and not np.any(np.asarray(theta["params"]["context"]))
        tasks = task_set.sample(jax.random.PRNGKey(4), "train", 2)
        env_tasks = layout.repeat_episodes(tasks, 2)
        per_task = jax.tree.map(lambda x: jnp.broadcast_to(x, (2,) + x.shape).astype(jnp.float32), theta)
        pre = cast(jnp.float64)(rollout(env, learner.policy.apply, per_task, env_tasks, jax.random.split(jax.random.PRNGKey(5), 2), 6))
        adv = jax.vmap(advantages.task_advantages, in_axes=(0, 0, None, None, None))(pre.obs, pre.reward, 0.99, 1.0, "linear")
        inner, inner_adv = jax.tree.map(lambda x: x[None], (pre, adv))
        phi = learner.adapt(theta, inner, inner_adv)
        moved = {"/".join(str(getattr(k, "key", k)) for k in path): float(jnp.abs(p - t[None]).max())
                 for (path, p), t in zip(jax.tree_util.tree_flatten_with_path(phi)[0], jax.tree.leaves(theta))}
        assert moved.pop("params/context") > 1e-4 and all(v == 0.0 for v in moved.values()), moved
        post, post_adv = pre, adv  # any fixed data will do for the derivative check
        loss = jax.jit(lambda t: learner.meta_loss(t, inner, inner_adv, post, post_adv))
        grad = jax.jit(jax.grad(loss))(theta)
        for direction in random_directions(theta, 3, seed=4):
            analytic, numeric = float(dot(grad, direction)), float(directional_fd(loss, theta, direction))
            assert abs(analytic - numeric) <= 1e-3 * abs(numeric) + 1e-10, (analytic, numeric)


@pytest.mark.parametrize("changes, message", [
    ({"context_size": -1}, "context_size must be an integer >= 0 (0: adapt every parameter); got -1"),
    ({"context_size": 4, "inner_step": "kl"}, "context_size 4 (the inner step adapts the context only) needs inner_step 'sgd'"),
    ({"context_size": 4, "learn_inner_lr": True}, "without learn_inner_lr; got inner_step 'sgd', learn_inner_lr True"),
])
def test_context_size_is_validated(changes, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        dataclasses.replace(CONFIG, **changes)
