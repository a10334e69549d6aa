"""Resolves a `--task-set` name to a TaskSet and the constructor of its batch env.

Names are the task sets registered with `envs.register_task_set` and served by
`envs.task_sets.get(name, seed)`: Meta-World's benchmarks ("ML1:reach-v3", "ML10", ...) and any set a
module registers when imported. Modules listed, comma separated, in the MJX_MAML_SUITES environment
variable are imported first (e.g. the tests' point mass, which registers "test:pointmass").
"""

from __future__ import annotations

import dataclasses
import importlib
import os
from typing import Any, Callable

import envs.task_sets

SUITE_MODULES_VAR = "MJX_MAML_SUITES"


@dataclasses.dataclass(frozen=True)
class Suite:
    """A task set and `make_env(family_names, group_size) -> BatchEnv` for its families."""

    task_set: Any
    make_env: Callable[[tuple[str, ...], int], Any]


def resolve(name: str, seed: int) -> Suite:
    """The Suite of task set `name` seeded with `seed` (`envs.task_sets.get`, after MJX_MAML_SUITES's imports).

    Raises:
      ValueError: if no registered task set is called `name`.
    """
    for module in filter(None, os.environ.get(SUITE_MODULES_VAR, "").split(",")):
        importlib.import_module(module.strip())
    task_set = envs.task_sets.get(name, seed)
    return Suite(task_set=task_set, make_env=task_set.make_env)
