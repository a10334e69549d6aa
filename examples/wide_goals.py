"""ML1W:<task>: ML1 with 1 000 training goals instead of 50, the same 50 test goals (registered from outside `envs`).

ML1 meta-trains on Meta-World's 50 task vectors of `seed` and meta-tests on the 50 of `seed + 1`.
A policy meta-trained on reach-v3's 50 adapts in one step to 92 % of them but to 82 % of the unseen
test goals, missing mostly those at the edges of the goal box (benchmarks/RESULTS.md §11, tenth
session): one step interpolates between the training goals. This set asks whether more training goals
close that gap: its training split holds `DRAWS` x 50 task vectors, Meta-World's own draws for the seeds
`seed`, `seed + 2`, ..., `seed + DRAWS` (ML1's training goals first; `seed + 1`, the test seed, left
out), and its test split is ML1's. It is not Meta-World's ML1 protocol (which fixes 50 training goals).
Measured (§11, eleventh session, `--preset large`, 3 seeds): one step reaches 66 / 84 / 82 % of ML1's
test goals, no more than with ML1's 50 training goals (76-82 %), and the goals near the box's faces stay hard.

    python -m mjx_maml.train --imports examples.wide_goals --task-set ML1W:reach-v3 --preset large
    python -m mjx_maml.evaluate --run-dir RUN --variants 50 --adapt-steps 1 --no-baseline   # ML1's test goals
"""

from __future__ import annotations

import numpy as np

from envs import task_sets

DRAWS = 20  # seeds drawn for the training split: DRAWS x 50 training goals


def ml1_wide(name: str, seed: int = 0) -> task_sets.TaskSet:
    """ML1 with DRAWS x 50 training goals (seeds seed, seed + 2, ..., seed + DRAWS) and ML1's 50 test goals."""
    ml1 = task_sets.ml1(name, seed)
    seeds = [seed, *range(seed + 2, seed + DRAWS + 1)]
    train = np.concatenate([task_sets.meta_world_rand_vecs([name], s)[name] for s in seeds])
    return task_sets.TaskSet(f"ML1W:{name}", ml1.train_families, ml1.test_families,
                             task_sets.task_batch({name: train}, False), ml1.test_tasks)


task_sets.register_task_set("ML1W:<task>", ml1_wide)
