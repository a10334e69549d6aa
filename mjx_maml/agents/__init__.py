"""The meta-RL algorithms, one module each; importing this package registers them
(`mjx_maml.learner.get_algorithm`)."""

from mjx_maml.agents import maml  # noqa: F401
