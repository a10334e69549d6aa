"""One meta-iteration is one compiled computation without host callbacks, on 1- and 2-family batches."""

from __future__ import annotations

import dataclasses

import jax
import numpy as np
import pytest

import envs.task_sets
from mjx_maml.agents.maml import MAMLConfig, MAMLLearner
from tests import pointmass

CONFIG = MAMLConfig(meta_batch_size=2, episodes_per_task=3, horizon=8, hidden_sizes=(8,))


@dataclasses.dataclass(frozen=True)
class CountingEnv(pointmass.PointMassVectorEnv):
    """Counts Python executions of reset, i.e. traces of the rollout."""

    traces: list = dataclasses.field(default_factory=list, compare=False, hash=False)

    def reset(self, rng, tasks):
        self.traces.append(1)
        return super().reset(rng, tasks)


def build(task_set_name="test:pointmass", config=CONFIG):
    task_set = envs.task_sets.get(task_set_name, 0)
    families = task_set.train_families
    env = CountingEnv(families, config.meta_batch_size * config.episodes_per_task)
    return env, MAMLLearner(config, env, task_set)


def primitive_names(jaxpr) -> set[str]:
    """Every primitive in a closed jaxpr, sub-jaxprs (scan, cond, pjit, custom_vjp ...) included."""
    names = set()
    for eqn in jaxpr.eqns:
        names.add(eqn.primitive.name)
        for param in eqn.params.values():
            for sub in param if isinstance(param, (tuple, list)) else (param,):
                if isinstance(sub, jax.extend.core.ClosedJaxpr):
                    names |= primitive_names(sub.jaxpr)
                elif isinstance(sub, jax.extend.core.Jaxpr):
                    names |= primitive_names(sub)
    return names


def has_callback(fn, *args) -> bool:
    closed = jax.make_jaxpr(fn)(*args)
    in_jaxpr = any("callback" in name for name in primitive_names(closed.jaxpr))
    in_hlo = "callback" in jax.jit(fn).lower(*args).as_text().lower()
    return in_jaxpr or in_hlo


def test_meta_iteration_compiles_once_without_host_callbacks():
    env, learner = build()
    state = learner.init(jax.random.PRNGKey(0))
    state, metrics = learner.meta_iteration(state, jax.random.PRNGKey(1))
    traces_after_first = len(env.traces)
    state, metrics = learner.meta_iteration(state, jax.random.PRNGKey(2))
    jax.block_until_ready(state)
    # One trace in all: pre- and post-adaptation rollouts share one scanned rollout (compiled once).
    assert traces_after_first == 1 and len(env.traces) == 1
    assert learner.meta_iteration._cache_size() == 1
    assert int(state.iteration) == 2
    assert all(np.isfinite(np.asarray(v)).all() for v in metrics.values())
    assert not has_callback(learner.meta_iteration, state, jax.random.PRNGKey(3))


def test_callback_detector_detects_callbacks():
    def with_callback(x):
        jax.debug.callback(print, x)
        return jax.lax.scan(lambda c, _: (c + jax.pure_callback(lambda y: y, c, c), None), x, None, length=2)[0]

    assert has_callback(with_callback, np.float32(1.0))
    assert not has_callback(lambda x: x + 1, np.float32(1.0))


def test_mixed_family_batch_reports_each_family():
    env, learner = build("test:pointmass2")
    assert env.batch_size == 2 * CONFIG.meta_batch_size * CONFIG.episodes_per_task
    state, metrics = learner.meta_iteration(learner.init(jax.random.PRNGKey(0)), jax.random.PRNGKey(1))
    assert metrics["post_success_per_family"].shape == (2,)
    assert learner.env_steps_per_iteration == 2 * env.batch_size * CONFIG.horizon


def test_env_batch_must_match_config():
    task_set = envs.task_sets.get("test:pointmass", 0)
    wrong = pointmass.PointMassVectorEnv(task_set.train_families, CONFIG.meta_batch_size)
    with pytest.raises(ValueError, match="batch_size"):
        MAMLLearner(CONFIG, wrong, task_set)
    long = dataclasses.replace(CONFIG, horizon=501)
    env = pointmass.PointMassVectorEnv(task_set.train_families, 6)
    with pytest.raises(ValueError, match="horizon 501"):
        MAMLLearner(long, env, task_set)
