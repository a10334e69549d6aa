"""examples/battery_removal.py: a task registered from outside `envs` resets, steps and rewards like a built-in one."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
from envs import registry, sawyer, task_sets
from examples import battery_removal
from tests.conftest import BATCH

NAME = battery_removal.BatteryRemovalV0.name
STEPS = 5
SCRIPTED_STEPS = 120
CLOSING_STEPS = 25  # the fingers take ~12 steps to close from fully open onto the 2 cm battery


def _tasks(seed: int = 0):
    return envs.sample_tasks(jax.random.PRNGKey(seed), NAME, BATCH, goal_observable=True)


def test_registered_after_the_builtin_families_and_served_by_task_sets():
    names = envs.task_names()
    assert names[: len(envs.TASK_NAMES)] == envs.TASK_NAMES and NAME not in envs.TASK_NAMES
    assert registry.family_index(NAME) == names.index(NAME) >= len(envs.TASK_NAMES)
    with pytest.raises(ValueError, match=f"task family '{NAME}' is already registered"):
        envs.register(battery_removal.BatteryRemovalV0)

    task_set = task_sets.get(f"ML1:{NAME}", seed=3)
    assert task_set.train_families == task_set.test_families == (NAME,)
    train = np.asarray(task_set.train_tasks.rand_vec)
    assert train.shape == (task_sets.N_GOALS, 6) and np.all(train[:, 3:] == 0)
    np.testing.assert_array_equal(train[:, :3], task_sets.meta_world_rand_vecs([NAME], 3)[NAME].astype(np.float32))
    assert (train[:, :3] >= np.float32(battery_removal.BatteryRemovalV0.rand_low)).all()
    assert (train[:, :3] <= np.float32(battery_removal.BatteryRemovalV0.rand_high)).all()
    assert not np.array_equal(train, np.asarray(task_set.test_tasks.rand_vec))  # test goals: seed + 1
    assert (np.asarray(task_set.train_tasks.family) == registry.family_index(NAME)).all()
    assert isinstance(task_set.make_env((NAME,), 2), envs.VectorEnv)


def test_reset_places_battery_receptacle_and_goal_from_the_task_vector(get_family_env):
    fam, tasks = get_family_env(NAME), _tasks()
    state = fam.reset(jax.random.PRNGKey(1), tasks)
    obs, rand_vec = np.asarray(state.obs), np.asarray(tasks.rand_vec)[:, :3]
    assert obs.shape == (BATCH, envs.OBS_SIZE) and np.isfinite(obs).all()
    np.testing.assert_allclose(obs[:, 4:6], rand_vec[:, :2], atol=1e-6)  # battery at the receptacle's centre
    np.testing.assert_allclose(obs[:, 6], battery_removal.BATTERY_HALF[2], atol=1e-3)  # resting on the table
    np.testing.assert_allclose(obs[:, 7:11], np.tile([0.0, 0.0, 0.0, 1.0], (BATCH, 1)), atol=1e-6)  # flat
    np.testing.assert_allclose(obs[:, 36:39], rand_vec, atol=1e-6)  # the goal (x, y, z) above it
    receptacle = envs.make(NAME).mj_model.body("receptacle").id
    body_pos = np.asarray(state.data[0].info["body_pos"])[:, receptacle]
    np.testing.assert_allclose(body_pos, np.c_[rand_vec[:, :2], np.zeros(BATCH)], atol=1e-6)
    assert (np.asarray(state.reward) == 0).all() and (np.asarray(state.info["success"]) == 0).all()


def test_steps_stay_valid_and_are_deterministic(get_family_env):
    fam = get_family_env(NAME)
    actions = jax.random.uniform(jax.random.PRNGKey(2), (STEPS, BATCH, envs.ACTION_SIZE), minval=-1.5, maxval=1.5)

    def run():
        state = fam.reset(jax.random.PRNGKey(0), _tasks())
        for t, a in enumerate(actions):
            state = fam.step(state, a)
            obs, reward = np.asarray(state.obs), np.asarray(state.reward)
            assert obs.shape == (BATCH, envs.OBS_SIZE) and reward.shape == (BATCH,)
            assert np.isfinite(obs).all() and np.isfinite(reward).all()
            assert ((reward >= 0) & (reward <= 10)).all()
            assert (obs[:, 0:3] >= sawyer.HAND_OBS_LOW - 1e-6).all() and (obs[:, 0:3] <= sawyer.HAND_OBS_HIGH + 1e-6).all()
            assert (np.asarray(state.info["steps"]) == t + 1).all()
        return np.asarray(state.obs), np.asarray(state.reward)

    first, second = run(), run()
    np.testing.assert_array_equal(first[0], second[0])
    np.testing.assert_array_equal(first[1], second[1])


def scripted_action(obs: np.ndarray, closing: np.ndarray) -> np.ndarray:
    """A hand-written lift: above the battery, down to the mocap floor, close, carry it to the goal.

    Args:
      obs: (B, 39) goal-observable observations.
      closing: (B,) int steps each env has spent closing its gripper (updated in place).
    Returns:
      (B, 4) actions: 10 x the hand's offset to its waypoint (clipped by the env), grip +1 / -1.
    """
    hand, battery, goal = obs[:, 0:3], obs[:, 4:7], obs[:, 36:39]
    xy_error = np.linalg.norm(hand[:, :2] - battery[:, :2], axis=1)
    approach = (closing == 0) & (xy_error > 0.01)
    descend = (closing == 0) & ~approach & (hand[:, 2] > 0.048)
    close = ~approach & ~descend & (closing < CLOSING_STEPS)
    waypoint = np.where(approach[:, None], np.c_[battery[:, :2], np.where(xy_error < 0.03, hand[:, 2], 0.15)], goal + [0.0, 0.0, 0.04])
    waypoint = np.where(descend[:, None], np.c_[battery[:, :2], np.zeros(len(obs))], waypoint)
    waypoint = np.where(close[:, None], hand, waypoint)
    closing += close
    grip = np.where(approach | descend, -1.0, 1.0)
    return np.c_[10.0 * (waypoint - hand), grip].astype(np.float32)


def test_scripted_lift_succeeds_and_reward_rises_with_the_lift(get_family_env):
    """All 20 variants out of the receptacle and held by step 120 (measured: first success at steps 67-79,
    all still held at step 500)."""
    fam = get_family_env(NAME)
    state = fam.reset(jax.random.PRNGKey(0), _tasks(seed=5))
    closing = np.zeros(BATCH, np.int64)
    rewards, succeeded = [], np.zeros(BATCH, bool)
    for _ in range(SCRIPTED_STEPS):
        state = fam.step(state, jnp.asarray(scripted_action(np.asarray(state.obs), closing)))
        rewards.append(np.asarray(state.reward))
        succeeded |= np.asarray(state.info["success"]) > 0
    rewards = np.stack(rewards)  # (T, B)
    assert succeeded.all(), f"{succeeded.sum()}/{BATCH} lifted the battery out"
    obs = np.asarray(state.obs)
    assert (obs[:, 6] - battery_removal.BATTERY_HALF[2] > battery_removal.RIM_Z + battery_removal.LIFT_MARGIN).all()
    np.testing.assert_array_equal(rewards[-1], 10.0)  # held above the rim at the end
    # Before the grasp (the first 20 steps only reach) the reward stays below the lift bonus's 1.
    assert (rewards[:20] < 1.0).all() and (rewards[:20].mean(0) < rewards[-1]).all()
