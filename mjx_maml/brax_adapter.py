"""A Brax `Env` over one of our MJX task families, so `brax.training.agents.ppo.train` can train it.

Brax's PPO wraps the env itself (`brax.envs.training.wrap`: VmapWrapper, EpisodeWrapper with
`episode_length` / `action_repeat`, AutoResetWrapper), so the adapter is a single, unbatched env:
`reset(rng) -> brax State` draws a fresh task variant from Meta-World's ranges
(`envs.sample_tasks`) with part of `rng` and resets to it; `step(state, action)` steps the family's
env. Our env State travels whole as the brax State's `pipeline_state` (AutoResetWrapper swaps it
for the first state of the episode when done). Observations are the 39-d Meta-World vector, actions
4-d in [-1, 1]; `metrics` carries the step's `success` and `reward`. `done` is always 0: Meta-World
never terminates, and its 500-step limit is a truncation, which Brax's EpisodeWrapper marks
(`info["truncation"]`, so PPO bootstraps the value there); an adapter that passed our env's own
`done` (1 at its last step) would make the wrapper record that step as a termination.

    env = BraxAdapter("reach-v3")
    envs.runtime.install_brax_compat()  # brax 0.14.2's ppo.train still calls jax.device_put_replicated
    make_policy, params, metrics = brax.training.agents.ppo.train.train(env, num_timesteps=..., episode_length=150, ...)
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from brax.envs.base import Env, State

import envs


def _metrics(inner) -> dict[str, jax.Array]:
    return {"success": inner.info["success"], "reward": inner.reward}


class BraxAdapter(Env):
    """Brax Env of one task family; every reset samples a new task variant.

    Args:
      name: task family, e.g. "reach-v3" (`envs.TASK_NAMES`).
      goal_observable: put the goal into the observation (MT-style; the default, since a single PPO
        policy cannot infer a hidden goal that changes every episode).
      impl: the physics, "jax", "warp" or "auto" (`envs.make`; checked before anything is built).
    """

    def __init__(self, name: str, goal_observable: bool = True, impl: str = "jax") -> None:
        self._name = name
        self._env = envs.make(name, impl=impl)
        self._goal_observable = goal_observable

    def reset(self, rng: jax.Array) -> State:
        task_rng, reset_rng = jax.random.split(rng)
        task = jax.tree.map(lambda x: x[0], envs.sample_tasks(task_rng, self._name, 1, self._goal_observable))
        inner = self._env.reset(reset_rng, task)
        return State(pipeline_state=inner, obs=inner.obs, reward=inner.reward, done=jnp.zeros_like(inner.done),
                     metrics=_metrics(inner))

    def step(self, state: State, action: jax.Array) -> State:
        """Steps the inner env; `state.info` (the brax wrappers' bookkeeping) is carried unchanged and
        `done` stays 0 (module docstring)."""
        inner = self._env.step(state.pipeline_state, action)
        return state.replace(pipeline_state=inner, obs=inner.obs, reward=inner.reward, metrics=_metrics(inner))

    @property
    def observation_size(self) -> int:
        return envs.OBS_SIZE

    @property
    def action_size(self) -> int:
        return envs.ACTION_SIZE

    @property
    def backend(self) -> str:
        return "mjx"
