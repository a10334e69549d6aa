"""`VectorEnv`: one jitted reset/step over a batch that mixes task families.

Each family has its own compiled MJX model (different bodies, joints and contact pairs), so a mixed
batch is laid out family-major with a static number of envs per family: the step `vmap`s each family's
step over its slice and concatenates the results. Every env therefore pays only for its own family's
physics. The alternative, one union model holding every family's objects (`envs.union.UnionVectorEnv`),
makes each env pay for all families' dofs and pairs under the JAX impl, but steps a mixed batch in one
physics call per union: what a GPU under MuJoCo Warp needs at small batches (envs/union.py).
"""

from __future__ import annotations

from collections.abc import Sequence

import jax

from envs import impls, layout, registry
from envs.core import ACTION_SIZE, OBS_SIZE, State, Task


class VectorEnv:
    """Steps `len(family_names) * group_size` envs: `group_size` consecutive envs per family, in order.

    `reset(rng, tasks)` takes a Task batch in that layout (as `envs.sample_tasks` and
    `TaskSet.sample` return it) and `step(state, actions)` takes (batch_size, 4) actions. The returned
    State has batched `obs` (B, 39), `reward` (B,), `done` (B,), `metrics`/`info` entries `success`,
    `truncation` (B,) and `steps` (B,); its `data` holds each family's own batched State.
    `impl` ("jax", "warp" or "auto"; envs/impls.py) is every family's physics implementation.
    """

    observation_size = OBS_SIZE
    action_size = ACTION_SIZE

    def __init__(self, family_names: Sequence[str], group_size: int, impl: str = "jax") -> None:
        impls.check(impl)
        self.family_names = check_batch(family_names, group_size)
        self.group_size = group_size
        self.batch_size = len(self.family_names) * group_size
        self.envs = tuple(registry.make(n, impl) for n in self.family_names)
        self.impl: str = self.envs[0].impl
        self.episode_length: int = self.envs[0].episode_length

    def _groups(self, tree):
        return layout.family_groups(tree, self.group_size)

    def combine(self, family_states: tuple[State, ...]) -> State:
        """The batch State of one batched State per family (the `data` of this env's states)."""
        return batch_state(family_states, layout.concat_families)

    def reset(self, rng: jax.Array, tasks: Task) -> State:
        """Resets every env. tasks: Task batch of `batch_size`, family-major (checked at trace time)."""
        check_tasks(tasks, self.batch_size, len(self.envs), self.group_size)
        keys = self._groups(jax.random.split(rng, self.batch_size))
        states = tuple(jax.vmap(env.reset)(k, t) for env, k, t in zip(self.envs, keys, self._groups(tasks)))
        return self.combine(states)

    def step(self, state: State, actions: jax.Array) -> State:
        """Steps every env. actions: (batch_size, 4)."""
        check_actions(actions, self.batch_size)
        states = tuple(
            jax.vmap(env.step)(s, a) for env, s, a in zip(self.envs, state.data, self._groups(actions))
        )
        return self.combine(states)


def batch_state(states: tuple[State, ...], concat) -> State:
    """A batch env's State of its parts' batched States: `data` holds them, every field the trainer
    reads is `concat` (a list of one tree per part -> the batch's tree) of theirs."""
    cat = lambda get: concat([get(s) for s in states])  # noqa: E731
    return State(
        data=states,
        obs=cat(lambda s: s.obs),
        reward=cat(lambda s: s.reward),
        done=cat(lambda s: s.done),
        metrics=cat(lambda s: s.metrics),
        info=cat(lambda s: {key: s.info[key] for key in ("success", "truncation", "steps")}),
    )


def check_batch(family_names: Sequence[str] | str, group_size: int) -> tuple[str, ...]:
    """The checked family names of a batch env of `group_size` envs per family (a name alone: one family).

    Raises:
      ValueError: for no family, an unknown one, `group_size` < 1, or families of unequal episode lengths.
    """
    if isinstance(family_names, str):
        family_names = (family_names,)
    if not family_names:
        raise ValueError("a batch env needs at least one task family")
    if group_size < 1:
        raise ValueError(f"group_size must be >= 1; got {group_size}")
    names = tuple(registry.check_name(n) for n in family_names)
    lengths = {n: registry.family_class(n).episode_length for n in names}
    if len(set(lengths.values())) != 1:
        raise ValueError(f"the families of one batch env must share an episode length; got {lengths}")
    return names


def check_tasks(tasks: Task, batch_size: int, n_families: int, group_size: int) -> None:
    """Checks (at trace time) that a Task batch has `batch_size` tasks."""
    if tasks.rand_vec.shape != (batch_size, tasks.rand_vec.shape[-1]):
        raise ValueError(
            f"expected {batch_size} tasks ({n_families} families x {group_size}); "
            f"got a batch of shape {tasks.rand_vec.shape[:-1]}"
        )


def check_actions(actions: jax.Array, batch_size: int) -> None:
    """Checks (at trace time) that actions have shape (batch_size, 4)."""
    if actions.shape != (batch_size, ACTION_SIZE):
        raise ValueError(f"actions must have shape ({batch_size}, {ACTION_SIZE}); got {actions.shape}")
