"""The seam between the drivers (`train`, `evaluate`, the benchmarks) and a meta-RL algorithm.

An algorithm is a config dataclass and a constructor `make_learner(config, env, task_set, mesh)`
returning a `MetaLearner`, registered under a name with `register_algorithm` (see
`mjx_maml.agents`). The drivers see only this protocol:

- `init(rng) -> state`, `meta_iteration(state, rng) -> (state, metrics)` (one jitted call),
- `state_template()`: a state of the right tree structure, shapes and dtypes to restore a checkpoint
  into (`mjx_maml.checkpoint`),
- `adapter(state) -> Adapter`: how the meta-learned policy adapts to a new task, which the evaluation
  runs on fresh data (`mjx_maml.adaptation.update_curve`).

An algorithm config is a frozen dataclass (validated in `__post_init__`) with at least
`episodes_per_task`, `horizon` (the evaluation's defaults), `meta_batch_size` (tasks per family per
iteration; on a CPU the trainer's default host-device count divides it) and
`envs_per_family(n_devices)` (the group size of one device's batch env, `envs.VectorEnv(families,
group_size)`; raises if the batch does not split over the devices). A learner also has
`env_steps_per_iteration` (the progress line and metrics.jsonl's `env_steps`).

A state is any pytree with an `iteration` () int32 leaf and an `rng` PRNGKey (the running key the
training loop splits every iteration).
"""

from __future__ import annotations

import importlib
from typing import Any, Callable, NamedTuple, Protocol

import jax

from mjx_maml.adaptation import AdvantageFn
from mjx_maml.policy import Policy
from mjx_maml.updates import Update


class Adapter(NamedTuple):
    """What adapting a meta-learned policy to new tasks needs (for `adaptation.update_curve`).

    Attributes:
      policy: the policy (with whatever the learner's state binds to it, e.g. observation statistics);
        a from-scratch baseline trains fresh params of the same policy.
      params: the meta-learned params every task starts from (no task axis).
      init_opt_state: `params -> opt_state` of `update` for one task.
      update: one update of one task from its fresh (E, T) samples.
      advantage_fn: advantages of one task's (E, T) samples from their obs, reward and success.
    """

    policy: Policy
    params: Any
    init_opt_state: Callable[[Any], Any]
    update: Update
    advantage_fn: AdvantageFn


class MetaLearner(Protocol):
    """A configured meta-RL algorithm over one batch env and task set."""

    env_steps_per_iteration: int

    def init(self, rng: jax.Array) -> Any: ...

    def meta_iteration(self, state: Any, rng: jax.Array) -> tuple[Any, dict[str, jax.Array]]: ...

    def state_template(self) -> Any: ...

    # `adapter(state, step_scale=s, max_kl=c)` where the learner can lengthen or cap its steps
    # (evaluate --inner-lr-scale, --inner-max-kl)
    def adapter(self, state: Any) -> Adapter: ...


class Algorithm(NamedTuple):
    """A registered algorithm: its config type, its learner's constructor and a one-line summary.

    `settings_field` names the TrainConfig field (and config.json key) holding its settings; empty:
    the algorithm's own name. A variant of an algorithm (e.g. the tests' fault-injecting wrapper of
    MAML-PPO) reuses that algorithm's settings this way.
    """

    config_type: type
    make_learner: Callable[..., MetaLearner]
    summary: str
    settings_field: str = ""


_ALGORITHMS: dict[str, Algorithm] = {}


def register_algorithm(name: str, algorithm: Algorithm) -> None:
    """Makes `algorithm` available to `train --algorithm name` (and to evaluation of its runs)."""
    if name in _ALGORITHMS and _ALGORITHMS[name] != algorithm:
        raise ValueError(f"algorithm {name!r} is already registered")
    _ALGORITHMS[name] = algorithm


def _register_builtin() -> None:
    from mjx_maml.agents import BUILTIN_MODULES

    for module in BUILTIN_MODULES:
        importlib.import_module(module)


def get_algorithm(name: str) -> Algorithm:
    """The registered algorithm `name`; a ValueError lists the registered ones."""
    _register_builtin()
    if name not in _ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; registered: {', '.join(sorted(_ALGORITHMS))}")
    return _ALGORITHMS[name]


def settings_field(name: str) -> str:
    """The TrainConfig field (config.json key) holding the settings of the registered algorithm `name`."""
    return get_algorithm(name).settings_field or name
