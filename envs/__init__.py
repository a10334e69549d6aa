"""MJX reimplementations of Meta-World v3 tasks: functional, jittable, vmappable envs.

    import envs
    envs.runtime.configure()                           # process settings, before JAX starts
    env = envs.make("push-v3")                          # impl="warp": MuJoCo Warp's kernels (envs/impls.py)
    tasks = envs.sample_tasks(rng, "push-v3", 8, goal_observable=True)
    state = jax.vmap(env.reset)(jax.random.split(rng, 8), tasks)
    state = jax.vmap(env.step)(state, actions)         # actions: (8, 4)

`envs.render(env, states)` draws states (any leading axes) as RGB frames with Meta-World's cameras
(the attribute is the function; the module's other names: `from envs.render import cameras, check_view`).
Mixed families step together through `envs.VectorEnv` (one physics call per family) or
`envs.union.UnionVectorEnv` (one per union scene, for the GPU); Meta-World's benchmark task sets are in
`envs.task_sets`. New task families register with `@envs.register`, new task sets with
`envs.register_task_set` (docs/adding_a_task.md). Importing `envs` sets no process-level state
(XLA flags, compile cache): `envs.runtime.configure()` does.
"""

from envs import runtime  # noqa: F401  (process-level settings: call envs.runtime.configure() first)
from envs import impls  # noqa: F401,E402  (the physics implementations: envs.make(name, impl="jax" | "warp" | "auto"))

runtime.import_mjx_quietly()  # before any module of ours imports MJX: drops its warp-lang notice
from envs import collision  # noqa: E402

collision.install()  # MJX's capsule-box collider drops contacts MuJoCo finds (envs/collision.py)
from envs.core import EPISODE_LENGTH, OBS_SIZE, ACTION_SIZE, State, Task
from envs.registry import make, make_tasks, register, sample_tasks, task_names
from envs.vector import VectorEnv
from envs.render import render
from envs import tasks  # noqa: F401  (registers the built-in families, in TASK_NAMES order)
from envs.task_sets import register_task_set

# The 50 built-in Meta-World families, bound at import; `task_names()` also lists families registered later.
TASK_NAMES: tuple[str, ...] = task_names()

__all__ = [
    "ACTION_SIZE",
    "EPISODE_LENGTH",
    "OBS_SIZE",
    "State",
    "TASK_NAMES",
    "Task",
    "VectorEnv",
    "impls",
    "make",
    "make_tasks",
    "register",
    "register_task_set",
    "render",
    "runtime",
    "sample_tasks",
    "task_names",
]
