"""Baselines, GAE and normalisation of one task's advantages; and that MAML learns the point mass."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs.task_sets
from mjx_maml import advantages
from mjx_maml.agents.maml import MAMLConfig, MAMLLearner
from mjx_maml.agents.maml_config import PAPER_SETTINGS
from tests import pointmass  # noqa: F401  (registers the task set "test:pointmass")


def test_discounted_cumsum_and_gae_reduce_to_returns():
    reward = jnp.array([[1.0, 2.0, 3.0]])
    np.testing.assert_allclose(advantages.discounted_cumsum(reward, 0.5), [[1 + 0.5 * 2 + 0.25 * 3, 2 + 1.5, 3]])
    value = jnp.array([[0.3, -0.2, 0.7]])
    # lambda = 1: GAE is the discounted return minus the baseline; lambda = 0: the TD error.
    np.testing.assert_allclose(
        advantages.gae(reward, value, 0.5, 1.0), advantages.discounted_cumsum(reward, 0.5) - value, rtol=1e-6
    )
    np.testing.assert_allclose(
        advantages.gae(reward, value, 0.5, 0.0), reward + 0.5 * jnp.array([[-0.2, 0.7, 0.0]]) - value, rtol=1e-6
    )


def test_linear_baseline_fits_a_function_of_its_features():
    obs = jax.random.normal(jax.random.PRNGKey(0), (3, 20, 39))
    features = advantages.linear_features(obs).reshape(-1, 82)
    assert features.shape == (60, 82)
    w = jax.random.normal(jax.random.PRNGKey(1), (82,))
    target = features @ w
    fitted = features @ advantages.fit_linear_baseline(features, target)
    np.testing.assert_allclose(fitted, target, rtol=1e-2, atol=1e-2 * float(jnp.abs(target).max()))


def test_value_baseline_explains_returns():
    obs = jax.random.uniform(jax.random.PRNGKey(0), (4, 30, 39))
    returns = jnp.sin(3 * obs[..., 0]) + obs[..., 1] ** 2
    features = advantages.linear_features(obs).reshape(-1, 82)
    fitted = jax.jit(advantages.fit_value_net)(features, returns.reshape(-1))
    assert jnp.mean((fitted - returns.reshape(-1)) ** 2) < 0.25 * jnp.var(returns)


@pytest.mark.parametrize("baseline", advantages.BASELINES)
def test_task_advantages_are_normalised(baseline):
    # 200 samples for 82 features: the baseline cannot fit the returns exactly (advantages stay O(1)).
    obs = jax.random.normal(jax.random.PRNGKey(0), (2, 100, 39))
    reward = jax.random.uniform(jax.random.PRNGKey(1), (2, 100)) * 10
    adv = jax.jit(advantages.task_advantages, static_argnums=(2, 3, 4))(obs, reward, 0.99, 0.95, baseline)
    assert adv.shape == (2, 100)
    assert abs(float(adv.mean())) < 1e-5 and float(adv.std()) == pytest.approx(1.0, rel=1e-4)


@pytest.mark.parametrize("settings", [PAPER_SETTINGS, {}], ids=["paper", "default"])
def test_maml_improves_post_adaptation_on_the_point_mass(settings):
    """Post-adaptation success over the last 20 of 120 meta-iterations is above that of the first 5
    (the default, whose TRPO step is not held back by an inner clip, is at ~0.5 by iteration 20)."""
    config = MAMLConfig(**{**settings, "meta_batch_size": 10, "episodes_per_task": 10, "horizon": 50,
                           "hidden_sizes": (32, 32), "outer_lr": 0.003})
    task_set = envs.task_sets.get("test:pointmass", 0)
    env = task_set.make_env(task_set.train_families, 100)
    learner = MAMLLearner(config, env, task_set)
    state = learner.init(jax.random.PRNGKey(0))
    post_success = []
    for _ in range(120):
        rng, key = jax.random.split(state.rng)
        state, metrics = learner.meta_iteration(state.replace(rng=rng), key)
        post_success.append(float(metrics["post_success"]))
    assert np.mean(post_success[-20:]) > np.mean(post_success[:5]) + 0.1, post_success
