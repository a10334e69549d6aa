"""Meta-RL trainers over MJX Meta-World envs: the learner seam (`mjx_maml.learner`), the algorithms
(`mjx_maml.agents`, MAML-PPO in `mjx_maml.agents.maml`), and the `train` / `evaluate` commands
(`python -m mjx_maml.train --help`).

Importing the package imports nothing heavy (the command lines parse their arguments before JAX
starts); the names below load their modules on first use.
"""

import importlib

_LAZY = {
    "MAMLConfig": "mjx_maml.agents.maml_config",
    "MAMLLearner": "mjx_maml.agents.maml",
    "TrainState": "mjx_maml.agents.maml",
    "Adapter": "mjx_maml.learner",
    "MetaLearner": "mjx_maml.learner",
    "get_algorithm": "mjx_maml.learner",
    "register_algorithm": "mjx_maml.learner",
}
__all__ = sorted(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'mjx_maml' has no attribute {name!r}")
