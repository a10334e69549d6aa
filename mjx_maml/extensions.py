"""Modules that extend the project from outside it: `--imports a.b c.d` on the train command line.

Importing such a module runs its registrations (`envs.register` for a task family, a task-set
registration, `mjx_maml.learner.register_algorithm` for an algorithm). A run records its imports in
config.json, so resuming and evaluating it import them again.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence


def import_modules(names: Sequence[str]) -> None:
    """Imports every module in `names` (dotted names, importable from sys.path or the working dir).

    Raises:
      ValueError: naming the module that failed to import and why.
    """
    for name in names:
        try:
            importlib.import_module(name)
        except ImportError as err:
            raise ValueError(f"--imports {name!r} failed to import: {err}") from err
