"""Fault injection for tests/test_faults.py (tests only): NaNs mid-run and a checkpoint save that hangs.

Imported through `--imports tests.fault_hooks` (or directly), it registers two algorithms that are
MAML-PPO with MAML-PPO's settings (`Algorithm.settings_field = "maml"`), except that from iteration
POISON_AT on their meta-iteration returns

- "test-nan-params": NaN parameters (the metrics of that iteration are still finite),
- "test-nan-grad-norm": a NaN `grad_norm` metric (the parameters stay finite).

With HANG_SAVE_VAR=<step> in the environment, importing it also makes the rename that finalises
checkpoint <step> (orbax writes `<step>.orbax-checkpoint-tmp-*`, then renames it to `<step>`) write
the marker file `<checkpoints>/hanging-<step>` and sleep instead, so that a test can kill the
process in the middle of that checkpoint's write.
"""

from __future__ import annotations

import functools
import os
import time
from pathlib import Path
from typing import Any, Callable

import jax
import jax.numpy as jnp

from mjx_maml.agents.maml import MAMLConfig, MAMLLearner
from mjx_maml.learner import Algorithm, register_algorithm

POISON_AT = 3
HANG_SAVE_VAR = "FAULT_HOOKS_HANG_SAVE_AT"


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


def _hang_on_final_rename(step: int) -> None:
    """Makes the os.rename that finalises checkpoint `step` mark itself and sleep until killed."""
    rename = os.rename

    def hanging_rename(src: Any, dst: Any, *args: Any, **kwargs: Any) -> None:
        dst_path = Path(dst)
        if dst_path.name == str(step) and ".orbax-checkpoint-tmp" in Path(src).name:
            (dst_path.parent / f"hanging-{step}").write_text(str(src))
            while True:
                time.sleep(1)
        rename(src, dst, *args, **kwargs)

    os.rename = hanging_rename


if os.environ.get(HANG_SAVE_VAR):
    _hang_on_final_rename(int(os.environ[HANG_SAVE_VAR]))
