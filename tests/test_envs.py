"""Env API behaviour: shapes, bounds, finiteness, determinism, truncation, mixing, sampling, errors."""

from __future__ import annotations

import hypothesis.extra.numpy as hnp
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import envs
from envs import layout, registry, sawyer, task_sets
from tests.conftest import BATCH, stepping_params

STEPS = 6
# Random, extreme and invalid action entries: NaN is replaced by 0 and +-inf clip to +-1 (documented in
# envs.core.sanitize_action), so none may turn the state non-finite.
ACTION_VALUES = st.one_of(
    st.floats(-1.0, 1.0, width=32),
    st.sampled_from([-1.0, 1.0, -1e6, 1e6, np.nan, np.inf, -np.inf]),
)


def _tasks(name: str, goal_observable: bool = True, seed: int = 0):
    return envs.sample_tasks(jax.random.PRNGKey(seed), name, BATCH, goal_observable=goal_observable)


def _check_state(state, tasks, name: str) -> None:
    obs, reward = np.asarray(state.obs), np.asarray(state.reward)
    assert obs.shape == (BATCH, envs.OBS_SIZE) and obs.dtype == np.float32
    assert reward.shape == (BATCH,) and reward.dtype == np.float32
    assert np.isfinite(obs).all() and np.isfinite(reward).all(), name
    assert all(np.isfinite(np.asarray(leaf)).all() for leaf in jax.tree.leaves(state.data[0].data))
    assert ((reward >= 0) & (reward <= 10)).all()
    for hand in (obs[:, 0:3], obs[:, 18:21]):
        assert (hand >= sawyer.HAND_OBS_LOW - 1e-6).all() and (hand <= sawyer.HAND_OBS_HIGH + 1e-6).all()
    assert ((obs[:, 3] >= 0) & (obs[:, 3] <= 1)).all()
    cls = registry.family_class(name)
    if cls.second_object_pose is sawyer.SawyerEnv.second_object_pose:  # one-object tasks: zero padding
        assert np.all(obs[:, 11:18] == 0) and np.all(obs[:, 29:36] == 0)
    goal = obs[:, 36:39]
    assert (goal >= np.asarray(cls.goal_low) - 1e-6).all() and (goal <= np.asarray(cls.goal_high) + 1e-6).all()
    success = np.asarray(state.info["success"])
    assert set(np.unique(success)) <= {0.0, 1.0}


@pytest.mark.parametrize("name", stepping_params(envs.TASK_NAMES))
@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(actions=hnp.arrays(np.float32, (STEPS, BATCH, envs.ACTION_SIZE), elements=ACTION_VALUES))
def test_random_and_extreme_actions_keep_state_valid(get_family_env, name, actions):
    fam = get_family_env(name)
    tasks = _tasks(name)
    state = fam.reset(jax.random.PRNGKey(1), tasks)
    _check_state(state, tasks, name)
    np.testing.assert_array_equal(np.asarray(state.obs[:, 0:18]), np.asarray(state.obs[:, 18:36]))
    for t in range(STEPS):
        previous = np.asarray(state.obs[:, 0:18])
        state = fam.step(state, jnp.asarray(actions[t]))
        _check_state(state, tasks, name)
        np.testing.assert_allclose(np.asarray(state.obs[:, 18:36]), previous, atol=1e-6)  # frame stack
        assert (np.asarray(state.info["steps"]) == t + 1).all()
        assert (np.asarray(state.done) == 0).all()


@pytest.mark.parametrize("name", stepping_params(envs.TASK_NAMES))
def test_same_rng_and_tasks_give_the_same_trajectory(get_family_env, name):
    fam = get_family_env(name)
    actions = jax.random.uniform(jax.random.PRNGKey(3), (4, BATCH, 4), minval=-1, maxval=1)

    def run():
        state = fam.reset(jax.random.PRNGKey(2), _tasks(name))
        for a in actions:
            state = fam.step(state, a)
        return np.asarray(state.obs), np.asarray(state.reward)

    first, second = run(), run()
    np.testing.assert_array_equal(first[0], second[0])
    np.testing.assert_array_equal(first[1], second[1])


@pytest.mark.parametrize("name", stepping_params(envs.TASK_NAMES))
def test_goal_hidden_zeroes_goal_slots(get_family_env, name):
    fam = get_family_env(name)
    state = fam.reset(jax.random.PRNGKey(0), _tasks(name, goal_observable=False))
    state = fam.step(state, jnp.zeros((BATCH, 4)))
    assert np.all(np.asarray(state.obs[:, 36:39]) == 0)
    visible = fam.step(fam.reset(jax.random.PRNGKey(0), _tasks(name, goal_observable=True)), jnp.zeros((BATCH, 4)))
    assert np.any(np.asarray(visible.obs[:, 36:39]) != 0)


def test_truncation_on_step_500_and_never_termination(get_family_env):
    fam = get_family_env("reach-v3")
    state = fam.reset(jax.random.PRNGKey(0), _tasks("reach-v3"))
    scan_steps = jax.jit(lambda s: jax.lax.scan(lambda s, _: (fam.vector.step(s, jnp.zeros((BATCH, 4))), s.done), s, None, length=499))
    state, dones = scan_steps(state)
    assert not np.asarray(dones).any()
    assert (np.asarray(state.info["steps"]) == 499).all() and not np.asarray(state.done).any()
    state = fam.step(state, jnp.zeros((BATCH, 4)))
    assert (np.asarray(state.done) == 1).all() and (np.asarray(state.info["truncation"]) == 1).all()


def test_mixed_family_batch_equals_per_family_batches(get_family_env):
    names = ("reach-v3", "drawer-close-v3")
    mixed = envs.VectorEnv(names, BATCH)
    tasks = [_tasks(n) for n in names]
    actions = jax.random.uniform(jax.random.PRNGKey(5), (3, BATCH, 4), minval=-1, maxval=1)
    key = jax.random.PRNGKey(4)
    state = jax.jit(mixed.reset)(key, jax.tree.map(lambda *x: jnp.concatenate(x), *tasks))
    step = jax.jit(mixed.step)
    singles = [get_family_env(n) for n in names]
    single_states = [f.reset(key, t) for f, t in zip(singles, tasks)]
    for a in actions:
        state = step(state, jnp.concatenate([a, -a]))
        single_states = [f.step(s, x) for f, s, x in zip(singles, single_states, (a, -a))]
    # The two programs are compiled separately, so float32 rounding may differ (1.2e-6 seen).
    np.testing.assert_allclose(np.asarray(state.obs), np.concatenate([np.asarray(s.obs) for s in single_states]), atol=1e-5)
    np.testing.assert_allclose(np.asarray(state.reward), np.concatenate([np.asarray(s.reward) for s in single_states]), atol=1e-5)


@pytest.mark.parametrize("name", envs.TASK_NAMES)
def test_sampled_tasks_lie_in_metaworld_ranges(name):
    cls = registry.family_class(name)
    sample = jax.jit(lambda key: envs.sample_tasks(key, name, 256))
    tasks = sample(jax.random.PRNGKey(0))
    k = len(cls.rand_low)
    vecs = np.asarray(tasks.rand_vec)
    assert vecs.shape == (256, 6) and np.all(vecs[:, k:] == 0)
    assert (vecs[:, :k] >= np.asarray(cls.rand_low, np.float32)).all()
    assert (vecs[:, :k] <= np.asarray(cls.rand_high, np.float32)).all()
    if cls.min_object_goal_xy > 0:
        obj_xy, goal_xy = cls.object_goal_xy(vecs[:, :k].T)
        assert (np.linalg.norm(np.asarray(obj_xy) - np.reshape(goal_xy, (2, -1)), axis=0) >= cls.min_object_goal_xy).all()
    assert (np.asarray(tasks.family) == registry.family_index(name)).all()


def test_task_set_sample_is_jittable_and_family_major():
    task_set = task_sets.ml1("push-v3", seed=0)
    tasks = jax.jit(lambda key: task_set.sample(key, "train", 10))(jax.random.PRNGKey(0))
    train = np.asarray(task_set.train_tasks.rand_vec)
    picked = np.asarray(tasks.rand_vec)
    assert picked.shape == (10, 6) and len(np.unique(picked, axis=0)) == 10
    assert all(any(np.array_equal(p, t) for t in train) for p in picked)
    assert not np.asarray(tasks.goal_observable).any()


def test_task_set_with_fewer_variants_samples_within_each_family():
    """A registered TaskSet need not have Meta-World's 50 variants per family."""
    vecs = np.random.default_rng(0).uniform(-0.1, 0.1, (6, 6)).astype(np.float32)
    pool = layout.concat_families([envs.make_tasks(name, vecs[i * 3:(i + 1) * 3], False)
                                   for i, name in enumerate(("reach-v3", "push-v3"))])
    task_set = task_sets.TaskSet("test:three", ("reach-v3", "push-v3"), ("reach-v3", "push-v3"), pool, pool)
    assert task_set.variants_per_family("train") == 3
    picked = np.asarray(task_set.sample(jax.random.PRNGKey(1), "train", 3).rand_vec)
    for f in range(2):  # each family's 3 variants, each once
        assert sorted(map(tuple, picked[f * 3:(f + 1) * 3])) == sorted(map(tuple, vecs[f * 3:(f + 1) * 3]))
    with pytest.raises(ValueError, match=r"tasks_per_family must be in \[1, 3\]"):
        task_set.sample(jax.random.PRNGKey(1), "train", 4)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: envs.make("pusj-v3"), "unknown task 'pusj-v3'; known tasks: reach-v3"),
        (lambda: envs.sample_tasks(jax.random.PRNGKey(0), "nope", 2), "unknown task 'nope'"),
        (lambda: envs.sample_tasks(jax.random.PRNGKey(0), "push-v3", 0), "n_per_family must be >= 1; got 0"),
        (lambda: envs.VectorEnv(("push-v3",), 0), "group_size must be >= 1; got 0"),
        (lambda: envs.VectorEnv((), 2), "at least one task family"),
        (lambda: envs.make_tasks("push-v3", np.zeros((2, 3)), True), r"shape \(n, 6\); got \(2, 3\)"),
        (lambda: task_sets.get("ML99"), "unknown task set 'ML99'; allowed: 'ML1:<task>'"),
        (lambda: task_sets.get("ML1:nope"), "unknown task 'nope'"),
        (lambda: task_sets.ml1("push-v3").sample(jax.random.PRNGKey(0), "train", 51), r"tasks_per_family must be in \[1, 50\] .*; got 51"),
        (lambda: task_sets.ml1("push-v3").sample(jax.random.PRNGKey(0), "val", 2), "split must be 'train' or 'test'; got 'val'"),
    ],
)
def test_bad_inputs_raise_clear_errors(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_bad_action_shapes_raise(get_family_env):
    fam = get_family_env("reach-v3")
    state = fam.reset(jax.random.PRNGKey(0), _tasks("reach-v3"))
    with pytest.raises(ValueError, match=r"actions must have shape \(20, 4\); got \(20, 3\)"):
        fam.step(state, jnp.zeros((BATCH, 3)))
    env = envs.make("reach-v3")
    single = jax.tree.map(lambda x: x[0], state.data[0])
    with pytest.raises(ValueError, match=r"action must have shape \(4,\).*got \(5,\)"):
        env.step(single, jnp.zeros(5))
    with pytest.raises(ValueError, match="expected 20 tasks"):
        fam.vector.reset(jax.random.PRNGKey(0), envs.sample_tasks(jax.random.PRNGKey(0), "reach-v3", 3))


@settings(max_examples=60, deadline=None)
@given(quat=hnp.arrays(np.float64, 4, elements=st.floats(-1, 1)).filter(lambda q: np.linalg.norm(q) > 0.1))
def test_scipy_quaternion_convention(quat):
    from scipy.spatial.transform import Rotation

    matrix = Rotation.from_quat(quat).as_matrix()
    ours = np.asarray(sawyer.scipy_quat_from_matrix(jnp.asarray(matrix, jnp.float32)))
    theirs = Rotation.from_matrix(matrix).as_quat()
    np.testing.assert_allclose(ours, theirs, atol=2e-4)
