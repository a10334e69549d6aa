"""MJX reimplementations of Meta-World v3 tasks: functional, jittable, vmappable envs.

    import envs
    env = envs.make("push-v3")
    tasks = envs.sample_tasks(rng, "push-v3", 8, goal_observable=True)
    state = jax.vmap(env.reset)(jax.random.split(rng, 8), tasks)
    state = jax.vmap(env.step)(state, actions)         # actions: (8, 4)

Mixed families step together through `envs.VectorEnv`; Meta-World's benchmark task sets are in
`envs.task_sets`. New task families register with `@envs.register`, new task sets with
`envs.register_task_set`.
"""

import importlib.metadata
import os


def _configure_xla_cpu() -> None:
    """Sets two XLA:CPU flags for jaxlib 0.10, before JAX creates its CPU backend.

    - `--xla_cpu_use_fusion_emitters=false`: with the fusion emitters (jaxlib 0.10's default) MJX's
      forward kinematics runs ~200x slower on CPU (measured: 27 ms vs 0.14 ms per kinematics call
      for the Sawyer scene on a 2-core EPYC).
    - `--xla_cpu_enable_concurrency_optimized_scheduler=false`: with that scheduler, executing one
      device's scanned env step vmapped over >= 448 envs deadlocks (every XLA thread parked, 0 %
      CPU; benchmarks/RESULTS.md §1); without it the same program runs at 512 and 4096 envs at the
      same speed as in chunks of 128. The batch split over several host devices still deadlocks at
      256 envs per device, which `lax.map` chunks route around.

    Both flags only affect CPU code generation. Later XLA releases removed the first and abort on
    unknown flags, so they are set for jaxlib 0.10 only; a flag already in XLA_FLAGS is left as given.
    """
    try:
        version = tuple(int(p) for p in importlib.metadata.version("jaxlib").split(".")[:2])
    except (importlib.metadata.PackageNotFoundError, ValueError):
        return
    if version != (0, 10):
        return
    flags = os.environ.get("XLA_FLAGS", "")
    for name, value in (("xla_cpu_use_fusion_emitters", "false"), ("xla_cpu_enable_concurrency_optimized_scheduler", "false")):
        if name not in flags:
            flags = f"{flags} --{name}={value}".strip()
    os.environ["XLA_FLAGS"] = flags


_configure_xla_cpu()

from envs.core import EPISODE_LENGTH, OBS_SIZE, ACTION_SIZE, State, Task  # noqa: E402
from envs.registry import make, make_tasks, register, sample_tasks, task_names  # noqa: E402
from envs.vector import VectorEnv  # noqa: E402
from envs import tasks  # noqa: E402, F401  (registers the built-in families, in TASK_NAMES order)
from envs.task_sets import register_task_set  # noqa: E402

# The 18 built-in Meta-World families, bound at import; `task_names()` also lists families registered later.
TASK_NAMES: tuple[str, ...] = task_names()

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
    "register",
    "register_task_set",
    "sample_tasks",
    "task_names",
]
