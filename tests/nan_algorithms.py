"""NaNs mid-run for tests/test_faults.py (tests only): poisoned variants of MAML-PPO.

Imported through `--imports tests.nan_algorithms` (or directly), it registers two algorithms that are
MAML-PPO with MAML-PPO's settings (`Algorithm.settings_field = "maml"`), except that from iteration
POISON_AT on their meta-iteration returns

- "test-nan-params": NaN parameters (the metrics of that iteration are still finite),
- "test-nan-grad-norm": a NaN `grad_norm` metric (the parameters stay finite).
"""

from __future__ import annotations

import functools
from typing import Any, Callable

import jax
import jax.numpy as jnp

from mjx_maml.agents.maml import MAMLConfig, MAMLLearner
from mjx_maml.learner import Algorithm, register_algorithm

POISON_AT = 3


def poisoned(meta_iteration: Callable, target: str, at: int = POISON_AT) -> Callable:
    """`meta_iteration(state, rng) -> (state, metrics)` with `target` ("params" or a metric's key) set to
    NaN in the results of iteration `at` and later."""

    def wrapped(state: Any, rng: jax.Array):
        state, metrics = meta_iteration(state, rng)
        poison = state.iteration >= at
        if target == "params":
            state = state.replace(params=jax.tree.map(lambda x: jnp.where(poison, jnp.nan, x), state.params))
        else:
            metrics = {**metrics, target: jnp.where(poison, jnp.nan, metrics[target])}
        return state, metrics

    return wrapped


class PoisonedLearner(MAMLLearner):
    """MAML-PPO whose jitted meta-iteration is `poisoned` in `target`."""

    def __init__(self, config: MAMLConfig, env: Any, task_set: Any, mesh: Any = None, *, target: str):
        super().__init__(config, env, task_set, mesh)
        self.meta_iteration = jax.jit(poisoned(self.meta_iteration, target))


for _target in ("params", "grad_norm"):
    register_algorithm(
        f"test-nan-{_target.replace('_', '-')}",
        Algorithm(MAMLConfig, functools.partial(PoisonedLearner, target=_target),
                  f"tests only: MAML-PPO with NaN {_target} from iteration {POISON_AT}", settings_field="maml"),
    )
