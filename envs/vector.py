"""`VectorEnv`: one jitted reset/step over a batch that mixes task families.

Each family has its own compiled MJX model (different bodies, joints and contact pairs), so a mixed
batch is laid out family-major with a static number of envs per family: the step `vmap`s each family's
step over its slice and concatenates the results. Every env therefore pays only for its own family's
physics. (The alternative, one union model holding every family's objects or a `lax.switch` per env,
makes each env pay for all families: under `vmap` a switch evaluates every branch.)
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
        if isinstance(family_names, str):
            family_names = (family_names,)
        if not family_names:
            raise ValueError("VectorEnv needs at least one task family")
        if group_size < 1:
            raise ValueError(f"group_size must be >= 1; got {group_size}")
        self.family_names = tuple(registry.check_name(n) for n in family_names)
        self.group_size = group_size
        self.batch_size = len(self.family_names) * group_size
        self.envs = tuple(registry.make(n, impl) for n in self.family_names)
        self.impl: str = self.envs[0].impl
        lengths = {env.name: env.episode_length for env in self.envs}
        if len(set(lengths.values())) != 1:
            raise ValueError(f"the families of one VectorEnv must share an episode length; got {lengths}")
        self.episode_length: int = self.envs[0].episode_length

    def _groups(self, tree):
        return layout.family_groups(tree, self.group_size)

    def combine(self, family_states: tuple[State, ...]) -> State:
        """The batch State of one batched State per family (the `data` of this env's states)."""
        cat = lambda get: layout.concat_families([get(s) for s in family_states])  # noqa: E731
        return State(
            data=family_states,
            obs=cat(lambda s: s.obs),
            reward=cat(lambda s: s.reward),
            done=cat(lambda s: s.done),
            metrics=cat(lambda s: s.metrics),
            info=cat(lambda s: {key: s.info[key] for key in ("success", "truncation", "steps")}),
        )

    def reset(self, rng: jax.Array, tasks: Task) -> State:
        """Resets every env. tasks: Task batch of `batch_size`, family-major (checked at trace time)."""
        if tasks.rand_vec.shape != (self.batch_size, tasks.rand_vec.shape[-1]):
            raise ValueError(
                f"expected {self.batch_size} tasks ({len(self.envs)} families x {self.group_size}); "
                f"got a batch of shape {tasks.rand_vec.shape[:-1]}"
            )
        keys = self._groups(jax.random.split(rng, self.batch_size))
        states = tuple(jax.vmap(env.reset)(k, t) for env, k, t in zip(self.envs, keys, self._groups(tasks)))
        return self.combine(states)

    def step(self, state: State, actions: jax.Array) -> State:
        """Steps every env. actions: (batch_size, 4)."""
        if actions.shape != (self.batch_size, ACTION_SIZE):
            raise ValueError(f"actions must have shape ({self.batch_size}, {ACTION_SIZE}); got {actions.shape}")
        states = tuple(
            jax.vmap(env.step)(s, a) for env, s, a in zip(self.envs, state.data, self._groups(actions))
        )
        return self.combine(states)
