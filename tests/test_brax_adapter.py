"""`mjx_maml.brax_adapter.BraxAdapter`: a Brax Env over our tasks that Brax's own PPO can train."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.envs.wrappers import training as brax_training

from envs.runtime import install_brax_compat
from mjx_maml.brax_adapter import BraxAdapter


def test_reset_and_step_shapes_under_brax_training_wrappers():
    """Traced only (jax.eval_shape: no MJX compile): single env, then as `ppo.train` wraps it."""
    env = BraxAdapter("reach-v3")
    assert (env.observation_size, env.action_size, env.backend) == (39, 4, "mjx")
    state = jax.eval_shape(env.reset, jax.random.PRNGKey(0))
    assert state.obs.shape == (39,) and state.reward.shape == () and state.done.shape == ()
    stepped = jax.eval_shape(env.step, state, jax.ShapeDtypeStruct((4,), jnp.float32))
    assert stepped.obs.shape == (39,) and set(stepped.metrics) == {"success", "reward"}

    wrapped = brax_training.wrap(env, episode_length=20, action_repeat=1)
    batch = jax.eval_shape(wrapped.reset, jax.ShapeDtypeStruct((3, 2), jnp.uint32))
    assert batch.obs.shape == (3, 39) and batch.done.shape == (3,) and batch.info["steps"].shape == (3,)
    stepped = jax.eval_shape(wrapped.step, batch, jax.ShapeDtypeStruct((3, 4), jnp.float32))
    assert stepped.obs.shape == (3, 39) and stepped.reward.shape == (3,)


@pytest.mark.slow
def test_brax_ppo_trains_reach():
    from brax.training.agents.ppo import train as ppo

    install_brax_compat()
    metrics_seen = []
    train = functools.partial(
        ppo.train, num_timesteps=2 * 4 * 8 * 5, episode_length=20, num_envs=4, batch_size=4, num_minibatches=2,
        unroll_length=5, num_updates_per_batch=1, num_evals=2, num_eval_envs=4, seed=0,
        progress_fn=lambda step, metrics: metrics_seen.append(metrics),
    )
    _, params, metrics = train(environment=BraxAdapter("reach-v3"))
    assert metrics_seen and "eval/episode_reward" in metrics
    assert all(np.isfinite(float(v)) for v in metrics.values() if np.ndim(v) == 0)
    assert all(np.all(np.isfinite(x)) for x in jax.tree.leaves(params))
