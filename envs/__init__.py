"""MJX reimplementations of Meta-World v3 tasks: functional, jittable, vmappable envs.

    import envs
    env = envs.make("push-v3")
    tasks = envs.sample_tasks(rng, "push-v3", 8, goal_observable=True)
    state = jax.vmap(env.reset)(jax.random.split(rng, 8), tasks)
    state = jax.vmap(env.step)(state, actions)         # actions: (8, 4)

Mixed families step together through `envs.VectorEnv`; Meta-World's benchmark task sets are in
`envs.benchmarks`.
"""

import importlib.metadata
import os


def _configure_xla_cpu() -> None:
    """Turns off XLA:CPU's fusion emitters for jaxlib 0.10, before JAX creates its CPU backend.

    With them (jaxlib 0.10's default) MJX's forward kinematics runs ~200x slower on CPU (measured:
    27 ms vs 0.14 ms per kinematics call for the Sawyer scene on a 2-core EPYC). The flag only affects
    CPU code generation; later XLA releases removed it and abort on unknown flags, so it is set for
    jaxlib 0.10 only.
    """
    try:
        version = tuple(int(p) for p in importlib.metadata.version("jaxlib").split(".")[:2])
    except (importlib.metadata.PackageNotFoundError, ValueError):
        return
    flags = os.environ.get("XLA_FLAGS", "")
    if version == (0, 10) and "xla_cpu_use_fusion_emitters" not in flags:
        os.environ["XLA_FLAGS"] = f"{flags} --xla_cpu_use_fusion_emitters=false".strip()


_configure_xla_cpu()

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
