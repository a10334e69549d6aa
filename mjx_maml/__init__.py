"""MAML-PPO meta-RL trainer over MJX Meta-World envs (see `mjx_maml.maml` for the algorithm and
`python -m mjx_maml.train --help` for the command)."""

from mjx_maml.maml import MAMLConfig, MetaLearner, TrainState, make_meta_learner

__all__ = ["MAMLConfig", "MetaLearner", "TrainState", "make_meta_learner"]
