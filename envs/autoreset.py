"""`AutoResetEnv`: a batch of envs that reset themselves, with Gymnasium's autoreset semantics, in JAX.

The trainers roll out fixed-length episodes and need no resets mid-rollout; a Gymnasium-style user
steps forever and expects each env to start a new episode, on a new task variant, when its episode
ends. This is that loop as two pure functions (Brax style), which `envs.gym` wraps for NumPy users:

    env = AutoResetEnv(envs.task_sets.get("MT1:push-v3"), "train", num_envs=8)
    state = jax.jit(env.reset)(jax.random.PRNGKey(0))
    state, out = jax.jit(env.step)(state, actions)     # actions: (8, 4); out: a Transition

Each env draws its task uniformly from its family's variants of the split at every reset (Meta-World's
`RandomTaskSelectWrapper`). An episode is truncated after `max_episode_steps` (Meta-World's 500 by
default) and, with `terminate_on_success`, terminated at its first success (Meta-World's
`AutoTerminateOnSuccessWrapper`). What follows the end of an episode is the autoreset mode's
(`gymnasium.vector.AutoresetMode`):

- "same_step" (Meta-World's default): the env resets in the step that ends the episode; that step
  returns the new episode's first observation, and the last one as `final_obs`.
- "next_step" (Gymnasium's default): the step that ends the episode returns its last observation; the
  next step ignores the env's action and returns the new episode's first observation with reward 0,
  `terminated` and `truncated` False.

Envs are laid out family-major (`envs.layout`), `num_envs / len(families)` per family.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from envs import layout, warp_physics
from envs.core import State, Task
from envs.vector import VectorEnv

AUTORESET_MODES = ("same_step", "next_step")


@struct.dataclass
class AutoResetState:
    """The batch's state between steps.

    Attributes:
      env: the `envs.VectorEnv` state of the batch (its `data`: per family, that family's State).
      rng: PRNGKey for the task draws of later resets.
      ended: (num_envs,) bool, the episode ended in the last step ("next_step" resets these next).
    """

    env: State
    rng: jax.Array
    ended: jax.Array

    @property
    def envs(self) -> tuple[State, ...]:
        """Per family, its envs' batched `State` (leading axis `num_envs / len(families)`)."""
        return self.env.data

    @property
    def obs(self) -> jax.Array:
        """(num_envs, 39) float32, the observation each env's next action answers."""
        return self.env.obs


@struct.dataclass
class Transition:
    """What one step returns, per env (leading axis num_envs).

    Attributes:
      obs: (B, 39) float32, the observation to act on next (a new episode's first, where one began).
      reward: (B,) float32, Meta-World's reward of the step (0 for a "next_step" reset).
      terminated: (B,) bool, success ended the episode (only with `terminate_on_success`).
      truncated: (B,) bool, the episode reached `max_episode_steps`.
      success: (B,) float32, 1.0 if the step succeeded (Meta-World's `info["success"]`).
      final_obs: (B, 39) float32, the ended episode's last observation where "same_step" reset an env
        (zeros elsewhere); reset: (B,) bool, which envs began a new episode in this step.
    """

    obs: jax.Array
    reward: jax.Array
    terminated: jax.Array
    truncated: jax.Array
    success: jax.Array
    final_obs: jax.Array
    reset: jax.Array


def _where(mask: jax.Array, a: Any, b: Any) -> Any:
    """Per env (leading axis), `a` where `mask` else `b`, over matching trees. Leaves that have no env
    axis (impl="warp": the contact buffer all envs share, `envs.warp_physics.is_shared_leaf`) are `b`'s,
    as `mjx.Data.where` keeps them."""

    def pick(path, x, y):
        if warp_physics.is_shared_leaf(path):
            return y
        return jnp.where(mask.reshape(mask.shape + (1,) * (x.ndim - 1)), x, y)

    return jax.tree_util.tree_map_with_path(pick, a, b)


class AutoResetEnv:
    """`num_envs` self-resetting envs over the `split` variants of a task set (see the module doc).

    Args:
      task_set: a task set (`envs.task_sets.get(name, seed)`) whose families are registered families.
      split: "train" or "test".
      num_envs: a multiple of the split's number of families.
      autoreset_mode: "same_step" or "next_step".
      terminate_on_success: end an episode at its first success.
      max_episode_steps: 1 to the families' episode length (500); default: that length.

    Raises:
      ValueError: naming the bad argument and what is allowed.
    """

    def __init__(self, task_set: Any, split: str, num_envs: int, autoreset_mode: str = "same_step",
                 terminate_on_success: bool = False, max_episode_steps: int | None = None) -> None:
        families = task_set.families(split)
        if not isinstance(num_envs, int) or num_envs < 1 or num_envs % len(families):
            raise ValueError(f"num_envs must be a positive multiple of the {len(families)} families of "
                             f"{task_set.name}'s {split} split; got {num_envs!r}")
        if autoreset_mode not in AUTORESET_MODES:
            raise ValueError(f"autoreset_mode must be one of {', '.join(AUTORESET_MODES)}; got {autoreset_mode!r}")
        self.families = families
        self.group_size = num_envs // len(families)
        self.vector = VectorEnv(families, self.group_size)  # the stepping; checks the names and episode lengths
        self.envs, self.episode_length = self.vector.envs, self.vector.episode_length
        max_episode_steps = self.episode_length if max_episode_steps is None else max_episode_steps
        if not isinstance(max_episode_steps, int) or not 1 <= max_episode_steps <= self.episode_length:
            raise ValueError(f"max_episode_steps must be an int in [1, {self.episode_length}] (the episode length "
                             f"of {', '.join(families)}); got {max_episode_steps!r}")
        self.task_set, self.split, self.num_envs = task_set, split, num_envs
        self.autoreset_mode, self.terminate_on_success = autoreset_mode, terminate_on_success
        self.max_episode_steps = max_episode_steps
        self._pool: Task = task_set.tasks(split)
        self._variants = task_set.variants_per_family(split)

    def _fresh(self, rng: jax.Array) -> State:
        """Every env reset on a task drawn uniformly (with replacement) from its family's variants."""
        index = jax.random.randint(rng, (len(self.families), self.group_size), 0, self._variants)
        return self.vector.reset(rng, layout.pick_variants(self._pool, len(self.families), index))

    def reset(self, rng: jax.Array) -> AutoResetState:
        """Every env on a freshly drawn task variant."""
        rng, draw = jax.random.split(rng)
        return AutoResetState(self._fresh(draw), rng, jnp.zeros(self.num_envs, bool))

    def step(self, state: AutoResetState, actions: jax.Array) -> tuple[AutoResetState, Transition]:
        """Steps every env with its action of `actions` (num_envs, 4), resetting as the mode says."""
        rng, draw = jax.random.split(state.rng)
        stepped = self.vector.step(state.env, actions)  # checks the actions' shape
        success, reward = stepped.info["success"], stepped.reward
        truncated = stepped.info["steps"] >= self.max_episode_steps
        terminated = (success > 0) & self.terminate_on_success
        ended = terminated | truncated
        reset = state.ended if self.autoreset_mode == "next_step" else ended
        fresh = jax.lax.cond(jnp.any(reset), self._fresh, lambda _: stepped, draw)
        masks = layout.family_groups(reset, self.group_size)
        env = self.vector.combine(tuple(_where(m, f, s) for m, f, s in zip(masks, fresh.data, stepped.data)))
        final_obs = jnp.where(reset[:, None], stepped.obs, 0.0)
        if self.autoreset_mode == "next_step":  # the reset step reports only the new episode's start
            zero = lambda x: jnp.where(reset, jnp.zeros_like(x), x)  # noqa: E731
            reward, success, terminated, truncated = map(zero, (reward, success, terminated, truncated))
            final_obs, ended = jnp.zeros_like(final_obs), ended & ~reset
        out = Transition(env.obs, reward, terminated, truncated, success, final_obs, reset)
        return AutoResetState(env, rng, ended), out
