"""examples/wide_goals.py: ML1W:<task> is ML1 with DRAWS x 50 training goals and ML1's test goals."""

from __future__ import annotations

import jax
import numpy as np

from envs import task_sets
from examples import wide_goals


def test_training_goals_widen_ml1_and_the_test_goals_are_ml1s():
    wide, ml1 = task_sets.get("ML1W:reach-v3", seed=3), task_sets.get("ML1:reach-v3", seed=3)
    train = np.asarray(wide.train_tasks.rand_vec)
    test = np.asarray(wide.test_tasks.rand_vec)
    assert wide.name == "ML1W:reach-v3" and wide.train_families == wide.test_families == ("reach-v3",)
    assert train.shape == (wide_goals.DRAWS * task_sets.N_GOALS, 6)
    np.testing.assert_array_equal(train[: task_sets.N_GOALS], np.asarray(ml1.train_tasks.rand_vec))  # ML1's first
    np.testing.assert_array_equal(test, np.asarray(ml1.test_tasks.rand_vec))
    assert len(np.unique(train, axis=0)) == len(train)  # DRAWS distinct seeds' draws
    assert not (np.abs(train[:, None] - test[None]).sum(-1) < 1e-9).any()  # the test seed is left out
    assert not bool(np.asarray(wide.train_tasks.goal_observable).any())  # goal hidden, as in ML1
    # the trainer's draw: distinct variants from the whole pool
    drawn = np.asarray(wide.sample(jax.random.PRNGKey(0), "train", 20).rand_vec)
    assert len(np.unique(drawn, axis=0)) == 20
