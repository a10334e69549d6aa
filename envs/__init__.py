"""MJX reimplementations of Meta-World v3 tasks: functional, jittable, vmappable envs.

    import envs
    env = envs.make("push-v3")
    tasks = envs.sample_tasks(rng, "push-v3", 8, goal_observable=True)
    state = jax.vmap(env.reset)(jax.random.split(rng, 8), tasks)
    state = jax.vmap(env.step)(state, actions)         # actions: (8, 4)

Mixed families step together through `envs.VectorEnv`; Meta-World's benchmark task sets are in
`envs.benchmarks`.
"""

import os

# XLA:CPU's fusion emitters (default in jax 0.10) compile MJX's forward kinematics into code that runs
# ~200x slower (measured: 27 ms vs 0.14 ms per kinematics call for the Sawyer scene on this CPU). The
# flag only affects CPU code generation and must be set before JAX creates its CPU backend.
_CPU_FLAG = "--xla_cpu_use_fusion_emitters=false"
if "xla_cpu_use_fusion_emitters" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {_CPU_FLAG}".strip()

from envs.core import EPISODE_LENGTH, OBS_SIZE, ACTION_SIZE, State, Task  # noqa: E402
from envs.registry import TASK_NAMES, make, make_tasks, sample_tasks  # noqa: E402
from envs.vector import VectorEnv  # noqa: E402

__all__ = [
    "ACTION_SIZE",
    "EPISODE_LENGTH",
    "OBS_SIZE",
    "State",
    "TASK_NAMES",
    "Task",
    "VectorEnv",
    "make",
    "make_tasks",
    "sample_tasks",
]
