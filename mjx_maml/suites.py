"""Resolves a `--task-set` name to a TaskSet and the constructor of its batch env.

Names are Meta-World benchmarks served by `envs.task_sets.get(name, seed)` and stepped by
`envs.VectorEnv` ("ML1:reach-v3", "ML10", ...). Extra task sets (e.g. the tests' point mass) come
from modules listed, comma separated, in the MJX_MAML_SUITES environment variable; each such
module defines `SUITES: dict[str, Callable[[seed], Suite]]`.
"""

from __future__ import annotations

import dataclasses
import importlib
import os
from typing import Any, Callable

SUITE_MODULES_VAR = "MJX_MAML_SUITES"


@dataclasses.dataclass(frozen=True)
class Suite:
    """A task set and `make_env(family_names, group_size) -> VectorEnv` for its families."""

    task_set: Any
    make_env: Callable[[tuple[str, ...], int], Any]


def extra_suites() -> dict[str, Callable[[int], Suite]]:
    """The task sets registered through MJX_MAML_SUITES."""
    suites: dict[str, Callable[[int], Suite]] = {}
    for module in filter(None, os.environ.get(SUITE_MODULES_VAR, "").split(",")):
        suites.update(importlib.import_module(module.strip()).SUITES)
    return suites


def resolve(name: str, seed: int) -> Suite:
    """The Suite of task set `name` seeded with `seed`.

    Raises:
      ValueError: if neither the extra suites nor `envs.task_sets` know `name`.
    """
    extra = extra_suites()
    if name in extra:
        return extra[name](seed)
    try:
        import envs
        import envs.task_sets
    except ImportError as err:
        raise ValueError(f"task set {name!r} needs the envs package, which failed to import: {err}") from err
    try:
        task_set = envs.task_sets.get(name, seed)
    except (KeyError, ValueError) as err:
        known = ", ".join(sorted(extra)) or "none"
        raise ValueError(
            f"unknown task set {name!r} ({err}); use a Meta-World benchmark such as 'ML1:reach-v3' or "
            f"'ML10', or one registered through {SUITE_MODULES_VAR} (registered: {known})"
        ) from err
    return Suite(task_set=task_set, make_env=envs.VectorEnv)
