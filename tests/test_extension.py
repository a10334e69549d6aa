"""The extension routes: `envs.register` (task families), `envs.register_task_set`, and `envs.layout`."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
from envs import layout, task_sets
from envs.sawyer import SawyerEnv
from envs.tasks.push import PushV3
from tests import pointmass


def _variant(**attrs) -> type:
    """A subclass of push-v3 (a complete task) with `attrs` overridden."""
    return type("Variant", (PushV3,), {"name": "test-extension-v0", **attrs})


class _NoReward(SawyerEnv):
    name = "test-extension-no-reward-v0"
    rand_low, rand_high = (0.0,) * 3, (0.1,) * 3
    goal_low, goal_high = (0.0,) * 3, (0.1,) * 3
    scene_spec = PushV3.scene_spec
    layout = PushV3.layout
    object_pose = PushV3.object_pose


@pytest.mark.parametrize(
    "cls, message",
    [
        (42, "envs.register takes a SawyerEnv subclass; got 42"),
        (dict, "envs.register takes a SawyerEnv subclass; got <class 'dict'>"),
        (_variant(name=""), "needs a `name`"),
        (type("Nameless", (SawyerEnv,), {}), r"Nameless needs a `name` .*got None"),
        (_NoReward, r"\('test-extension-no-reward-v0'\) must define reward"),
        (_variant(rand_high=(0.1, 0.7, 0.02)), r"rand_low and rand_high must have the same length, 1 to 6; got \(6,\) and \(3,\)"),
        (_variant(rand_low=(0.0,) * 7, rand_high=(0.1,) * 7), "must have the same length, 1 to 6; got"),
        (_variant(goal_low=(0.0, 0.0), goal_high=(0.1, 0.1)), r"goal_low and goal_high must have the same length, 3; got \(2,\)"),
        (_variant(goal_low=(0.2, 0.8, 0.0)), r"need finite goal_low <= goal_high; got \(0.2, 0.8, 0.0\)"),
        (_variant(rand_low=("a",) * 6), "rand_low and rand_high must be sequences of numbers"),
        (_variant(name="push-v3"), r"task family 'push-v3' is already registered \(by envs.tasks.push.PushV3\)"),
    ],
)
def test_register_rejects_invalid_or_duplicate_classes(cls, message):
    before = envs.task_names()
    with pytest.raises(ValueError, match=message):
        envs.register(cls)
    assert envs.task_names() == before


def test_register_is_a_class_decorator_and_names_extend_task_names():
    assert envs.register(cls := _variant(name="test-extension-decorated-v0")) is cls
    names = envs.task_names()
    assert names[-1] == "test-extension-decorated-v0" and names[: len(envs.TASK_NAMES)] == envs.TASK_NAMES
    tasks = envs.sample_tasks(jax.random.PRNGKey(0), "test-extension-decorated-v0", 3)
    assert (np.asarray(tasks.family) == len(names) - 1).all()
    assert task_sets.get("MT1:test-extension-decorated-v0").train_families == ("test-extension-decorated-v0",)


def test_registered_task_sets_exact_names_and_patterns():
    made = []

    def factory(seed):
        """One line for describe()."""
        made.append(seed)
        return task_sets.ml1("reach-v3", seed)

    envs.register_task_set("test-extension:reach", factory)
    envs.register_task_set("TESTX:<family>", lambda family, seed: task_sets.mt1(family, seed), "MT1 under another name")
    assert task_sets.get("test-extension:reach", 7).train_families == ("reach-v3",) and made == [7]
    mt = task_sets.get("TESTX:push-v3", 2)
    assert mt.train_families == ("push-v3",) and np.asarray(mt.train_tasks.goal_observable).all()
    described = dict(task_sets.describe())
    assert described["test-extension:reach"] == "One line for describe()."
    assert described["TESTX:<family>"] == "MT1 under another name"
    assert list(described)[:5] == ["ML1:<task>", "MT1:<task>", "ML10", "MT10", "PAPER"]
    assert {"test:pointmass", "test:pointmass2"} <= set(described)  # registered by tests/pointmass.py
    with pytest.raises(ValueError, match=r"unknown task set 'nope'; allowed: 'ML1:<task>'.*'test-extension:reach', 'TESTX:<family>'"):
        task_sets.get("nope")


@pytest.mark.parametrize(
    "name, factory, message",
    [
        ("ML10", lambda seed: None, "task set 'ML10' is already registered"),
        ("ML1:push-v3", lambda seed: None, "task set 'ML1:push-v3' overlaps the registered 'ML1:<task>'"),
        ("test:<x>", lambda x, seed: None, "task set 'test:<x>' overlaps the registered 'test:pointmass'"),
        ("two words", lambda seed: None, "task set name must be a name without spaces or a pattern"),
        ("a<b", lambda seed: None, "task set name must be a name without spaces or a pattern"),
        ("fine-name", "not callable", "the factory of task set 'fine-name' must be callable"),
    ],
)
def test_register_task_set_rejects(name, factory, message):
    with pytest.raises(ValueError, match=message):
        envs.register_task_set(name, factory)


def test_a_factory_must_return_a_task_set():
    envs.register_task_set("test-extension:broken", lambda seed: {"train_families": ("reach-v3",)})
    with pytest.raises(TypeError, match="'test-extension:broken' returned dict, not a task set"):
        task_sets.get("test-extension:broken")


def test_a_non_mjx_task_set_makes_its_own_env():
    task_set = task_sets.get("test:pointmass2", 0)
    assert isinstance(task_set, task_sets.TaskSetLike) and isinstance(task_set, pointmass.PointMassTaskSet)
    env = task_set.make_env(task_set.train_families, 3)
    assert isinstance(env, pointmass.PointMassVectorEnv) and env.batch_size == 6
    assert task_sets.get("ML1:reach-v3", 0).make_env is envs.VectorEnv


# ----------------------------------------------------------------------------- envs.layout
def _batch(n: int) -> dict[str, jax.Array]:
    return {"i": jnp.arange(n), "v": jnp.arange(2 * n, dtype=jnp.float32).reshape(n, 2)}


def test_concat_families_and_family_groups_invert_each_other():
    families = [_batch(3), jax.tree.map(lambda x: x + 100, _batch(3))]
    batch = layout.concat_families(families)
    np.testing.assert_array_equal(batch["i"], [0, 1, 2, 100, 101, 102])
    for group, family in zip(layout.family_groups(batch, 3), families, strict=True):
        jax.tree.map(np.testing.assert_array_equal, group, family)


def test_repeat_episodes_repeats_each_task_consecutively():
    np.testing.assert_array_equal(layout.repeat_episodes(_batch(3), 2)["i"], [0, 0, 1, 1, 2, 2])


def test_device_major_gives_each_device_a_family_major_share():
    # 2 families x 4 tasks over 2 devices: device 0 gets tasks 0-1 of each family, device 1 tasks 2-3.
    batch = {"i": jnp.array([0, 1, 2, 3, 10, 11, 12, 13])}
    np.testing.assert_array_equal(layout.device_major(batch, 2, 2)["i"], [0, 1, 10, 11, 2, 3, 12, 13])
    np.testing.assert_array_equal(layout.device_major(batch, 2, 1)["i"], batch["i"])


def test_pick_variants_indexes_each_familys_own_pool():
    pool = {"i": jnp.array([0, 1, 2, 10, 11, 12])}  # 2 families x 3 variants
    np.testing.assert_array_equal(layout.pick_variants(pool, 2, np.array([[2, 0], [1, 1]]))["i"], [2, 0, 11, 11])
    picked = jax.jit(lambda idx: layout.pick_variants(pool, 2, idx))(jnp.array([[1], [2]]))
    np.testing.assert_array_equal(picked["i"], [1, 12])


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: layout.concat_families([]), "needs at least one batch"),
        (lambda: layout.repeat_episodes(_batch(2), 0), "episodes must be >= 1; got 0"),
        (lambda: layout.family_groups(_batch(5), 2), "a batch of 5 does not split into groups of 2"),
        (lambda: layout.device_major(_batch(6), 4, 1), "a batch of 6 does not split into 4 families"),
        (lambda: layout.device_major(_batch(6), 2, 2), "3 tasks per family do not split over 2 devices"),
        (lambda: layout.pick_variants(_batch(6), 2, np.zeros((3, 1), int)), r"index must have shape \(2, N\); got \(3, 1\)"),
    ],
)
def test_layout_errors_name_the_sizes(call, message):
    with pytest.raises(ValueError, match=message):
        call()
