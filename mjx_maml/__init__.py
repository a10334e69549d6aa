"""Meta-RL trainers over MJX Meta-World envs: the learner seam (`mjx_maml.learner`), the algorithms
(`mjx_maml.agents`, MAML-PPO in `mjx_maml.agents.maml`), and the `train` / `evaluate` commands
(`python -m mjx_maml.train --help`)."""

from mjx_maml.agents.maml import MAMLConfig, MAMLLearner, TrainState
from mjx_maml.learner import Adapter, MetaLearner, get_algorithm, register_algorithm

__all__ = ["Adapter", "MAMLConfig", "MAMLLearner", "MetaLearner", "TrainState", "get_algorithm", "register_algorithm"]
