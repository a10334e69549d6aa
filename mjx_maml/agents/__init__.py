"""The meta-RL algorithms, one module each (`maml`: MAML-PPO), with their settings in plain-Python
`<algorithm>_config` modules. `mjx_maml.learner.get_algorithm` imports the built-in algorithm modules,
which register themselves."""

BUILTIN_MODULES: tuple[str, ...] = ("mjx_maml.agents.maml",)
