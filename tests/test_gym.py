"""The Gymnasium envs (`envs.gym`) and the JAX autoreset env under them (`envs.autoreset`).

Short episodes (`max_episode_steps`) keep the autoreset cases a few steps long; the envs of one
configuration are shared (module fixtures) so each program compiles once.
"""

from __future__ import annotations

import functools

import gymnasium
import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import envs
import envs.gym  # noqa: F401  (registers the mjx_maml/... ids)
from envs import task_sets
from envs.autoreset import AutoResetEnv
from mjx_maml.policy import gaussian_log_prob

N, T = 4, 5  # envs, steps per episode
REFERENCE = "tests/data/metaworld"
TOL = {"rtol": 1e-5, "atol": 1e-5}  # the wrapper's jitted program and the direct calls round differently (~1 ulp)


@pytest.fixture(scope="module")
def same_step():
    return gymnasium.make_vec("mjx_maml/MT1-reach-v3", num_envs=N, max_episode_steps=T)


@pytest.fixture(scope="module")
def next_step():
    return gymnasium.make_vec("mjx_maml/MT1-reach-v3", num_envs=N, max_episode_steps=T,
                              autoreset_mode=AutoresetMode.NEXT_STEP)


def actions(seed: int, n: int = N) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (n, 4)).astype(np.float32)


@functools.cache
def direct(family: str):
    """The family's own batched reset and step, jitted once: (reset(keys, tasks), step(states, actions))."""
    env = envs.make(family)
    return jax.jit(jax.vmap(env.reset)), jax.jit(jax.vmap(env.step))


def direct_reset_obs(family: str, tasks) -> np.ndarray:
    """The first observations of `tasks` (a batch) from the family's own reset, unwrapped."""
    return np.asarray(direct(family)[0](jax.random.split(jax.random.PRNGKey(0), len(tasks.family)), tasks).obs)


def test_make_vec_as_the_readme_shows_with_meta_worlds_spaces():
    vec = gymnasium.make_vec("mjx_maml/MT1-push-v3", num_envs=8)
    assert isinstance(vec, gymnasium.vector.VectorEnv) and vec.num_envs == 8
    assert vec.single_action_space == gymnasium.spaces.Box(-1.0, 1.0, (4,), np.float32)
    space = vec.single_observation_space
    assert space.shape == (39,) and space.dtype == np.float64
    push = envs.make("push-v3")
    np.testing.assert_array_equal(space.low[36:], push.goal_low)
    np.testing.assert_array_equal(space.high[36:], push.goal_high)
    np.testing.assert_array_equal(space.low[:3], [-0.525, 0.348, -0.0525])
    assert vec.observation_space.shape == (8, 39) and vec.action_space.shape == (8, 4)
    assert vec.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP  # Meta-World's default
    hidden = gymnasium.make_vec("mjx_maml/ML1-train-push-v3", num_envs=1).single_observation_space
    assert (hidden.low[36:] == 0).all() and (hidden.high[36:] == 0).all()


@pytest.mark.parametrize("family", ["push-v3", "drawer-close-v3"])
def test_recorded_meta_world_observations_lie_in_the_space(family):
    """Every observation the real Meta-World returned (goal observable) is inside our Box: the bounds
    are not tighter than Meta-World's."""
    recorded = np.load(f"{REFERENCE}/{family}.npz")
    space = envs.gym.make_vec(family, 1).single_observation_space
    obs = recorded["obs"].reshape(-1, 39).astype(np.float64)
    assert (obs >= space.low - 1e-6).all() and (obs <= space.high + 1e-6).all()


def test_vector_steps_equal_the_envs_own_steps(same_step):
    """Before any episode ends, the Gymnasium env returns what the family's env returns for the same
    tasks and actions (cast to float64), up to rounding."""
    obs, info = same_step.reset(seed=3)
    family_state = same_step.unwrapped._state.envs[0]  # the AutoResetEnv's state of its one family
    np.testing.assert_array_equal(obs, np.asarray(family_state.obs, np.float64))
    np.testing.assert_allclose(obs, direct_reset_obs("reach-v3", family_state.info["task"]), **TOL)
    step = direct("reach-v3")[1]
    state = family_state
    for t in range(T - 1):
        a = actions(t)
        obs, reward, terminated, truncated, info = same_step.step(a)
        state = step(state, jnp.asarray(a))
        np.testing.assert_allclose(obs, np.asarray(state.obs, np.float64), **TOL)
        np.testing.assert_allclose(reward, np.asarray(state.reward, np.float64), **TOL)
        np.testing.assert_array_equal(info["success"], np.asarray(state.info["success"], np.float64))
        assert obs.dtype == np.float64 and reward.dtype == np.float64 and terminated.dtype == bool
        assert not terminated.any() and not truncated.any() and "final_obs" not in info


def test_same_step_autoreset_returns_the_new_episode_and_the_final_obs(same_step):
    same_step.reset(seed=4)
    for t in range(T - 1):
        last_obs, *_ = same_step.step(actions(t))
    old_tasks = same_step.unwrapped._state.envs[0].info["task"]
    stepped = direct("reach-v3")[1](same_step.unwrapped._state.envs[0], jnp.asarray(actions(T)))
    obs, reward, terminated, truncated, info = same_step.step(actions(T))
    assert truncated.all() and not terminated.any()
    np.testing.assert_allclose(info["final_obs"], np.asarray(stepped.obs, np.float64), **TOL)
    np.testing.assert_allclose(reward, np.asarray(stepped.reward, np.float64), **TOL)
    assert info["_final_obs"].all() and info["_final_info"].all()
    new_tasks = same_step.unwrapped._state.envs[0].info["task"]
    np.testing.assert_allclose(obs, direct_reset_obs("reach-v3", new_tasks), **TOL)
    assert not np.array_equal(np.asarray(new_tasks.rand_vec), np.asarray(old_tasks.rand_vec))  # new variants drawn
    pool = np.asarray(task_sets.get("MT1:reach-v3").train_tasks.rand_vec)
    assert all((pool == v).all(-1).any() for v in np.asarray(new_tasks.rand_vec))  # from MT1's 50
    obs, reward, terminated, truncated, info = same_step.step(actions(T + 1))  # a fresh episode's first step
    assert not truncated.any() and "final_obs" not in info


def test_next_step_autoreset_ignores_the_action_and_reports_a_fresh_start(next_step):
    next_step.reset(seed=5)
    for t in range(T):
        obs, reward, terminated, truncated, info = next_step.step(actions(t))
    assert truncated.all()
    obs, reward, terminated, truncated, info = next_step.step(actions(99))
    assert (reward == 0).all() and not truncated.any() and not terminated.any() and not info["_success"].any()
    np.testing.assert_allclose(obs, direct_reset_obs("reach-v3", next_step.unwrapped._state.envs[0].info["task"]), **TOL)
    obs, reward, terminated, truncated, info = next_step.step(actions(100))
    assert (reward > 0).all() and info["_success"].all()


def test_reset_seed_makes_task_draws_reproducible(same_step):
    first, _ = same_step.reset(seed=11)
    again, _ = same_step.reset(seed=11)
    other, _ = same_step.reset(seed=12)
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, other)


def test_terminate_on_success_ends_the_episode_at_the_first_success():
    """Meta-World's scripted reach policy succeeds within a few dozen steps: terminated at that step."""
    from metaworld.policies import SawyerReachV3Policy

    vec = gymnasium.make_vec("mjx_maml/MT1-reach-v3", num_envs=2, terminate_on_success=True)
    policy = SawyerReachV3Policy()
    obs, _ = vec.reset(seed=0)
    ended = np.zeros(2, bool)
    for _ in range(200):
        obs, reward, terminated, truncated, info = vec.step(np.stack([policy.get_action(o) for o in obs]))
        np.testing.assert_array_equal(terminated, info["success"] > 0)  # success ends the episode at once
        if terminated.any():
            np.testing.assert_array_equal(info["_final_obs"], terminated)  # ... and resets it (same_step)
        ended |= terminated
        if ended.all():
            break
    assert ended.all() and not truncated.any()


def test_single_env_passes_gymnasiums_checker():
    env = gymnasium.make("mjx_maml/MT1-reach-v3")
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert isinstance(reward, float) and set(info) == {"success"}


@pytest.mark.parametrize(("call", "message"), [
    (lambda: envs.gym.make_vec("ML10", 3, split="train"), "num_envs must be a positive multiple of the 10 families"),
    (lambda: envs.gym.make_vec("push-v3", 2, autoreset_mode="sometimes"), "autoreset_mode must be one of"),
    (lambda: envs.gym.make_vec("push-v3", 2, max_episode_steps=501), "max_episode_steps must be an int in [1, 500]"),
    (lambda: envs.gym.make_vec("push-v9", 2), "unknown task family or task set 'push-v9'"),
    (lambda: envs.gym.make_vec("ML1:push-v3", 2, split="val"), "split must be 'train' or 'test'"),
    (lambda: gymnasium.make_vec("mjx_maml/MT1", num_envs=2), "this id needs env_name=<family>"),
])
def test_bad_arguments_are_refused_naming_the_value(call, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        call()


def test_bad_action_shape_is_refused(same_step):
    same_step.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must have shape \(4, 4\); got \(4, 3\)"):
        same_step.step(np.zeros((4, 3)))


def test_registered_ids_cover_every_family_and_the_multi_family_sets():
    ids = set(envs.gym.REGISTERED)
    for family in envs.TASK_NAMES:
        assert {f"mjx_maml/MT1-{family}", f"mjx_maml/ML1-train-{family}", f"mjx_maml/ML1-test-{family}"} <= ids
    assert {"mjx_maml/MT1", "mjx_maml/ML1-train", "mjx_maml/ML10-train", "mjx_maml/ML10-test", "mjx_maml/PAPER-test"} <= ids
    assert ("mjx_maml/MT10" in ids) == all(f in envs.TASK_NAMES for f in task_sets.MT10)
    vec = gymnasium.make_vec("mjx_maml/MT1", num_envs=2, env_name="reach-v3")
    assert vec.unwrapped.env.task_set.name == "MT1:reach-v3"


def test_jax_autoreset_env_has_the_same_semantics_under_jit():
    """The JAX-side env the Gymnasium one wraps, driven directly: truncation every T steps, a task draw
    at each reset, the step count starting over."""
    env = AutoResetEnv(task_sets.get("ML1:reach-v3"), "test", num_envs=2, max_episode_steps=3)
    state = jax.jit(env.reset)(jax.random.PRNGKey(0))
    step = jax.jit(env.step)
    truncations = []
    for t in range(7):
        state, out = step(state, jnp.zeros((2, 4)))
        truncations.append(bool(out.truncated.all()))
        assert int(state.envs[0].info["steps"][0]) == (t + 1) % 3
    assert truncations == [False, False, True, False, False, True, False]
    assert not bool(state.envs[0].info["task"].goal_observable.any())  # ML1: goal hidden


def test_a_small_ppo_improves_through_the_vector_env():
    """A minimal PPO (JAX policy, NumPy data through the Gymnasium API, GAE bootstrapped at
    truncations from `final_obs`) raises reach-v3's mean step reward within a few updates."""
    vec = gymnasium.make_vec("mjx_maml/MT1-reach-v3", num_envs=8, max_episode_steps=50)
    obs_dim, rollout_len, gamma, lam = 39, 100, 0.99, 0.95

    def init(key, sizes=(obs_dim, 32, 32)):
        keys = jax.random.split(key, 2 * len(sizes))
        layers = [{"w": jax.random.normal(k, (a, b)) / np.sqrt(a), "b": jnp.zeros(b)} for k, a, b in zip(keys, sizes, sizes[1:])]
        pi = {"w": jax.random.normal(keys[-1], (sizes[-1], 4)) * 0.01, "b": jnp.zeros(4)}
        v = {"w": jax.random.normal(keys[-2], (sizes[-1], 1)) * 0.01, "b": jnp.zeros(1)}
        return {"pi_body": layers, "v_body": [dict(layer) for layer in layers], "pi": pi, "v": v, "log_std": jnp.full(4, -0.5)}

    def body(layers, x):
        for layer in layers:
            x = jnp.tanh(x @ layer["w"] + layer["b"])
        return x

    def heads(p, obs):
        mean = body(p["pi_body"], obs) @ p["pi"]["w"] + p["pi"]["b"]
        value = (body(p["v_body"], obs) @ p["v"]["w"] + p["v"]["b"])[..., 0]
        return mean, value

    @jax.jit
    def act(p, obs, key):
        mean, value = heads(p, obs)
        action = mean + jnp.exp(p["log_std"]) * jax.random.normal(key, mean.shape)
        return action, gaussian_log_prob(mean, p["log_std"], action), value

    def loss(p, obs, action, logp_old, adv, ret):
        mean, value = heads(p, obs)
        ratio = jnp.exp(gaussian_log_prob(mean, p["log_std"], action) - logp_old)
        adv = (adv - adv.mean()) / (adv.std() + 1e-8)
        pg = -jnp.minimum(ratio * adv, jnp.clip(ratio, 0.8, 1.2) * adv).mean()
        return pg + 0.5 * ((value - ret) ** 2).mean()

    optimizer = optax.adam(3e-3)

    @jax.jit
    def update(p, opt_state, batch):
        for _ in range(4):
            grads = jax.grad(loss)(p, *batch)
            updates, opt_state = optimizer.update(grads, opt_state)
            p = optax.apply_updates(p, updates)
        return p, opt_state

    key = jax.random.PRNGKey(0)
    params = init(key)
    opt_state = optimizer.init(params)
    obs, _ = vec.reset(seed=0)
    mean_rewards = []
    for _ in range(12):
        buf = {k: [] for k in ("obs", "action", "logp", "value", "reward", "done", "bootstrap")}
        for _ in range(rollout_len):
            key, sub = jax.random.split(key)
            action, logp, value = jax.device_get(act(params, jnp.asarray(obs, jnp.float32), sub))
            next_obs, reward, terminated, truncated, info = vec.step(np.clip(action, -1, 1))
            ended = terminated | truncated
            bootstrap = np.zeros(8)
            if ended.any():  # same_step: the value of the ended episode's last observation
                bootstrap = np.where(truncated, np.asarray(heads(params, jnp.asarray(info["final_obs"], jnp.float32))[1]), 0.0)
            for k, x in zip(buf, (obs, action, logp, value, reward, ended, bootstrap)):
                buf[k].append(x)
            obs = next_obs
        b = {k: np.asarray(v, np.float32) for k, v in buf.items()}
        last_value = np.asarray(heads(params, jnp.asarray(obs, jnp.float32))[1])
        adv, gae = np.zeros_like(b["reward"]), np.zeros(8, np.float32)
        for t in reversed(range(rollout_len)):
            next_value = np.where(b["done"][t] > 0, b["bootstrap"][t], last_value if t == rollout_len - 1 else b["value"][t + 1])
            delta = b["reward"][t] + gamma * next_value - b["value"][t]
            gae = delta + gamma * lam * np.where(b["done"][t] > 0, 0.0, 1.0) * gae
            adv[t] = gae
        flat = lambda x: jnp.asarray(x.reshape(rollout_len * 8, *x.shape[2:]))  # noqa: E731
        batch = tuple(map(flat, (b["obs"], b["action"], b["logp"], adv, adv + b["value"])))
        params, opt_state = update(params, opt_state, batch)
        mean_rewards.append(float(b["reward"].mean()))
    assert np.mean(mean_rewards[-3:]) > np.mean(mean_rewards[:3]) + 0.5, mean_rewards
