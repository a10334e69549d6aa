"""Gymnasium envs over the MJX tasks: a `gymnasium.vector.VectorEnv` (NumPy in, NumPy out) and a single env.

    import gymnasium as gym
    import envs.gym  # registers the mjx_maml/... ids (or pass "envs.gym:mjx_maml/MT1-push-v3")

    vec = gym.make_vec("mjx_maml/MT1-push-v3", num_envs=8)
    obs, info = vec.reset(seed=0)                                   # obs: (8, 39) float64
    obs, reward, terminated, truncated, info = vec.step(vec.action_space.sample())
    info["success"]                                                 # (8,) float64

The ids mirror Meta-World 3's (`Meta-World/MT1` with `env_name=...`, `Meta-World/ML1-train`, ...):

| id | tasks | goal |
|---|---|---|
| `mjx_maml/MT1` (`env_name=`), `mjx_maml/MT1-<family>` | MT1's 50 variants | observable |
| `mjx_maml/ML1-train` / `-test` (`env_name=`), `mjx_maml/ML1-train-<family>` / `-test-` | ML1's 50 train / test goals | hidden |
| `mjx_maml/ML10-train` / `-test`, `mjx_maml/PAPER-train` / `-test` | that split's families (vector only) | hidden |
| `mjx_maml/MT10` | MT10 (vector only) | observable |

Keyword arguments (`gym.make_vec(id, num_envs, **kwargs)`): `seed` (the benchmark seed choosing the
50 task vectors, as Meta-World's; default 0), `autoreset_mode` ("same_step", Meta-World's default, or
"next_step", Gymnasium's; an `AutoresetMode` works too), `terminate_on_success`, `max_episode_steps`
(at most 500). Semantics (task draw per reset, truncation, autoreset) are `envs.autoreset`'s, which
JAX users can call directly. Spaces equal Meta-World's: actions Box(-1, 1, (4,), float32),
observations Box(39,) float64 with the hand box, gripper [-1, 1], unbounded object slots and the
goal space (or zeros with the goal hidden); a multi-family id's observation space is the union of
its families' boxes. `reset(seed=s)` seeds the task draws and resets; the physics itself is
deterministic. Every step is one jitted call on JAX's default device. A Gymnasium env is often a
program's first use of JAX, so constructing one calls `envs.runtime.configure()` (XLA:CPU flags, the
compile cache) if JAX's backends have not started yet.

A family or task set registered after this module is imported (`envs.register`,
`envs.register_task_set`) is reached through `make_vec(name, num_envs)` / `make(name)` directly.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium
import jax
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode

from envs import registry, runtime, task_sets
from envs.autoreset import AUTORESET_MODES, AutoResetEnv
from envs.core import ACTION_SIZE, OBS_SIZE

NAMESPACE = "mjx_maml"
_MODES = {"same_step": AutoresetMode.SAME_STEP, "next_step": AutoresetMode.NEXT_STEP}


@dataclasses.dataclass(frozen=True)
class Spec:
    """Which tasks an env steps: a task set (`envs.task_sets` name) and its split."""

    task_set: str
    split: str = "train"


def resolve(name: str, split: str | None = None) -> Spec:
    """The Spec of a family name ("push-v3": MT1, goal observable) or a task-set name ("ML1:push-v3";
    split default "train"). Raises a ValueError naming the name and what is allowed."""
    if name in registry.task_names():
        return Spec(f"MT1:{name}", split or "train")
    known = [pattern for pattern, _ in task_sets.describe()]
    if ":" not in name and name not in known:
        raise ValueError(f"unknown task family or task set {name!r}; families: {', '.join(registry.task_names())}; "
                         f"task sets: {', '.join(known)}")
    if split not in (None, "train", "test"):
        raise ValueError(f"split must be 'train' or 'test'; got {split!r}")
    return Spec(name, split or "train")


def _autoreset_mode(mode: str | AutoresetMode) -> str:
    """"same_step" / "next_step" from either spelling (ours, or Gymnasium's AutoresetMode or its value)."""
    if mode in _MODES:
        return mode
    try:
        return {v: k for k, v in _MODES.items()}[AutoresetMode(mode)]
    except (ValueError, KeyError):
        raise ValueError(f"autoreset_mode must be one of {', '.join(AUTORESET_MODES)} (or AutoresetMode.SAME_STEP / "
                         f"NEXT_STEP); got {mode!r}") from None


def observation_space(env: AutoResetEnv) -> spaces.Box:
    """Meta-World's observation Box of one env (the union over the families of a mixed batch)."""
    observable = bool(np.asarray(env.task_set.tasks(env.split).goal_observable).any())
    bounds = [family.observation_bounds(observable) for family in env.envs]
    low, high = np.min([b[0] for b in bounds], axis=0), np.max([b[1] for b in bounds], axis=0)
    return spaces.Box(low, high, (OBS_SIZE,), np.float64)


ACTION_SPACE = spaces.Box(-1.0, 1.0, (ACTION_SIZE,), np.float32)


def _rng(seed: int | None) -> jax.Array:
    if seed is None:
        seed = int(np.random.SeedSequence().generate_state(1)[0])
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be an int or None; got {seed!r}")
    return jax.random.PRNGKey(int(seed))


class MjxVectorEnv(gymnasium.vector.VectorEnv):
    """`num_envs` envs of `name` (a family or task-set name, see `resolve`) as a Gymnasium VectorEnv.

    `reset(seed=None, options=None) -> (obs (B, 39) float64, info)`;
    `step(actions (B, 4)) -> (obs, reward (B,) float64, terminated (B,) bool, truncated (B,) bool, info)`.
    `info["success"]` (B,) float64 every step (with Gymnasium's `_success` mask); under "same_step",
    `info["final_obs"]` (B, 39) and `info["final_info"]["success"]` where an episode ended (masks
    `_final_obs`, `_final_info`).
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, name: str, num_envs: int, split: str | None = None, seed: int = 0,
                 autoreset_mode: str | AutoresetMode = "same_step", terminate_on_success: bool = False,
                 max_episode_steps: int | None = None) -> None:
        spec = resolve(name, split)
        if not runtime.backends_started():
            runtime.configure()
        task_set = task_sets.get(spec.task_set, seed)
        self.env = AutoResetEnv(task_set, spec.split, num_envs, _autoreset_mode(autoreset_mode),
                                terminate_on_success, max_episode_steps)
        self.num_envs = num_envs
        self.metadata = {**self.metadata, "autoreset_mode": _MODES[self.env.autoreset_mode]}
        self.single_observation_space = observation_space(self.env)
        self.single_action_space = ACTION_SPACE
        self.observation_space = gymnasium.vector.utils.batch_space(self.single_observation_space, num_envs)
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space, num_envs)
        self._reset, self._step = jax.jit(self.env.reset), jax.jit(self.env.step)
        self._state = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if options:
            raise ValueError(f"reset options are not supported; got {sorted(options)}")
        super().reset(seed=seed)
        self._state = self._reset(_rng(seed))
        obs = np.asarray(self._state.obs, np.float64)
        return obs, {}

    def step(self, actions):
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        actions = np.asarray(actions, np.float32)
        if actions.shape != (self.num_envs, ACTION_SIZE):
            raise ValueError(f"actions must have shape ({self.num_envs}, {ACTION_SIZE}); got {actions.shape}")
        self._state, out = self._step(self._state, actions)
        out = jax.device_get(out)
        mask = np.ones(self.num_envs, bool)
        info: dict[str, Any] = {"success": out.success.astype(np.float64), "_success": mask}
        if self.env.autoreset_mode == "next_step":
            info["_success"] = ~out.reset
        elif out.reset.any():
            info["final_obs"] = out.final_obs.astype(np.float64)
            info["_final_obs"] = out.reset
            info["final_info"] = {"success": np.where(out.reset, out.success, 0.0).astype(np.float64), "_success": out.reset}
            info["_final_info"] = out.reset
        return (np.asarray(out.obs, np.float64), out.reward.astype(np.float64), out.terminated, out.truncated, info)


class MjxEnv(gymnasium.Env):
    """One env of a single-family `name` (see `resolve`) as a Gymnasium Env, for `gymnasium.make` and
    `gymnasium.utils.env_checker.check_env`. Each `reset` draws a task variant; after an episode ends,
    `step` raises until `reset` is called (Meta-World raises past its 500 steps too)."""

    metadata = {"render_modes": []}

    def __init__(self, name: str, split: str | None = None, seed: int = 0, terminate_on_success: bool = False,
                 max_episode_steps: int | None = None) -> None:
        self._vec = MjxVectorEnv(name, 1, split, seed, "next_step", terminate_on_success, max_episode_steps)
        if len(self._vec.env.families) != 1:
            raise ValueError(f"{name!r} has {len(self._vec.env.families)} families; use make_vec for a mixed batch")
        self.observation_space = self._vec.single_observation_space
        self.action_space = self._vec.single_action_space
        self._ended = True

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(2**31))
        obs, _ = self._vec.reset(seed=seed, options=options)
        self._ended = False
        return obs[0], {}

    def step(self, action):
        if self._ended:
            raise RuntimeError("the episode has ended (or not begun); call reset()")
        obs, reward, terminated, truncated, info = self._vec.step(np.asarray(action, np.float32)[None])
        self._ended = bool(terminated[0] or truncated[0])
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), {"success": float(info["success"][0])}


def make_vec(name: str, num_envs: int, **kwargs: Any) -> MjxVectorEnv:
    """`MjxVectorEnv(name, num_envs, **kwargs)`: a family ("push-v3": its MT1 tasks) or a task set."""
    return MjxVectorEnv(name, num_envs, **kwargs)


def make(name: str, **kwargs: Any) -> MjxEnv:
    """`MjxEnv(name, **kwargs)`: one env of a family or a single-family task set."""
    return MjxEnv(name, **kwargs)


def _ids() -> dict[str, dict[str, Any]]:
    """Every id to register and the fixed kwargs it stands for (`env_name` left to the caller: None)."""
    ids: dict[str, dict[str, Any]] = {"MT1": {"prefix": "MT1"}, "ML1-train": {"prefix": "ML1", "split": "train"},
                                      "ML1-test": {"prefix": "ML1", "split": "test"}}
    for family in registry.task_names():
        ids[f"MT1-{family}"] = {"name": f"MT1:{family}"}
        for split in ("train", "test"):
            ids[f"ML1-{split}-{family}"] = {"name": f"ML1:{family}", "split": split}
    multi = {"ML10": (task_sets.ML10_TRAIN + task_sets.ML10_TEST, True), "PAPER": (task_sets.PAPER_TRAIN + task_sets.PAPER_TEST, True),
             "MT10": (task_sets.MT10, False)}
    for set_name, (families, has_splits) in multi.items():
        if all(f in registry.task_names() for f in families):
            for split in ("train", "test") if has_splits else ("train",):
                ids[f"{set_name}-{split}" if has_splits else set_name] = {"name": set_name, "split": split}
    return ids


def _creator(fixed: dict[str, Any], vector: bool):
    def create(env_name: str | None = None, num_envs: int = 1, **kwargs: Any):
        if "prefix" in fixed:
            if env_name is None:
                raise ValueError(f"this id needs env_name=<family>; families: {', '.join(registry.task_names())}")
            name, split = f"{fixed['prefix']}:{env_name}", fixed.get("split")
        else:
            if env_name is not None:
                raise ValueError(f"this id fixes its tasks ({fixed['name']}); got env_name={env_name!r}")
            name, split = fixed["name"], fixed.get("split")
        if vector:
            return MjxVectorEnv(name, num_envs, split=split, **kwargs)
        kwargs.pop("autoreset_mode", None)
        return MjxEnv(name, split=split, **kwargs)
    return create


def register_gymnasium_envs() -> list[str]:
    """Registers the `mjx_maml/...` ids (see the module doc) with Gymnasium; returns them. Idempotent."""
    registered = []
    for suffix, fixed in _ids().items():
        env_id = f"{NAMESPACE}/{suffix}"
        if env_id not in gymnasium.registry:
            single = "prefix" in fixed or ":" in fixed["name"]  # MT1 / ML1: one family; the others: vector only
            gymnasium.register(id=env_id, entry_point=_creator(fixed, False) if single else None,
                               vector_entry_point=_creator(fixed, True))
        registered.append(env_id)
    return registered


REGISTERED = register_gymnasium_envs()
