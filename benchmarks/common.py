"""Shared pieces of the benchmark scripts: the env-stepping program, task batches, the action
stream, subprocess workers and the machine description recorded with every result.

The scripts run from the repository root as `python benchmarks/<script>.py` with the package installed
(`pip install -e .`). Importing this module calls `envs.runtime.configure(compile_cache=None)`: XLA's
CPU flags before JAX starts; no compilation cache, so measured compile times are real unless
JAX_COMPILATION_CACHE_DIR turns JAX's cache on (gpu_session.sh's WARM=1).
"""

from __future__ import annotations

import concurrent.futures
import datetime
import functools
import json
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

import envs
import envs.task_sets
import jax
import jax.numpy as jnp
import numpy as np
from envs import layout, warp_physics
from envs.scene import FRAME_SKIP
from jax.sharding import Mesh, NamedSharding, PartitionSpec as P

envs.runtime.configure(compile_cache=None)  # before anything starts JAX's backends

ACTION_STREAMS = 16  # env i of a batch follows action stream i % ACTION_STREAMS
ACTION_SEED = 0
TASK_SEED = 0  # ML1(name, seed) train tasks; env i of a family gets task i % 50
RESULT_PREFIX = "RESULT "


# ----------------------------------------------------------------------------- actions and tasks
def action_stream(steps: int, streams: int = ACTION_STREAMS, seed: int = ACTION_SEED) -> np.ndarray:
    """(streams, steps, 4) float32 uniform in [-1, 1]: the random actions both simulators step with."""
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (streams, steps, envs.ACTION_SIZE)).astype(np.float32)


@functools.lru_cache(maxsize=None)
def ml1_task_vectors(name: str) -> np.ndarray:
    """(50, k) the ML1(name, TASK_SEED) train task vectors (identical to Meta-World's, see envs.task_sets)."""
    return envs.task_sets.meta_world_rand_vecs([name], TASK_SEED)[name]


# ----------------------------------------------------------------------------- the stepping program
class SteppingProgram:
    """`batch_size` envs of `families` stepped `steps` times in one jitted `lax.scan`.

    The batch is split into blocks of `block` envs, each a `VectorEnv(families, block / len(families))`
    (family-major). Blocks are spread over `n_devices` devices with `shard_map` on a 1-D mesh (inputs
    placed with `NamedSharding` on the batch axis); a device with one block `vmap`s it directly (plain
    vmap), one with several steps them one after another with `lax.map` (chunking). Env `i` of the
    global batch (blocks in order, family-major inside a block) uses action stream `i % 16` and the
    ML1 train task `j % 50` of its family (j its index inside its family's group). `impl`: the
    envs' physics ("jax", "warp" or "auto"; envs/impls.py); `mixed_step`: "per-family" (a block is a
    `VectorEnv`), "union" or "union-elliptic" (an `envs.union.UnionVectorEnv`: one physics call per
    union scene; `envs.task_sets.MIXED_STEPS`).
    """

    def __init__(self, families: tuple[str, ...], batch_size: int, steps: int, n_devices: int = 1, chunk: int = 0,
                 impl: str = "jax", mixed_step: str = "per-family"):
        n_fam = len(families)
        local = batch_size // n_devices
        block = chunk or local
        if batch_size % n_devices or local % block or block % n_fam:
            raise ValueError(
                f"batch {batch_size} must split into {n_devices} devices x blocks of {block} envs, "
                f"each a multiple of {n_fam} families"
            )
        self.families, self.batch_size, self.steps = families, batch_size, steps
        self.n_devices, self.block = n_devices, block
        self.n_blocks = batch_size // block
        self.blocks_per_device = self.n_blocks // n_devices
        self.env = envs.task_sets.batch_env_factory(impl, mixed_step)(families, block // n_fam)
        self.mesh = Mesh(np.array(jax.devices()[:n_devices]), ("batch",))

    # Inputs --------------------------------------------------------------------------------------
    def tasks(self):
        """Task batch with leaves (n_blocks, block, ...)."""
        g = self.env.group_size
        per_block = []
        for b in range(self.n_blocks):
            fam_tasks = []
            for name in self.families:
                vecs = ml1_task_vectors(name)
                index = (b * g + np.arange(g)) % len(vecs)
                fam_tasks.append(envs.make_tasks(name, vecs[index], goal_observable=False))
            per_block.append(layout.concat_families(fam_tasks))
        return jax.tree.map(lambda *xs: jnp.stack(xs), *per_block)

    def actions(self) -> np.ndarray:
        """(steps, n_blocks, block, 4) actions from `action_stream`."""
        stream = action_stream(self.steps)
        env_index = np.arange(self.batch_size) % ACTION_STREAMS
        return np.ascontiguousarray(stream[env_index].transpose(1, 0, 2)).reshape(self.steps, self.n_blocks, self.block, -1)

    def sharding(self, spec: P) -> NamedSharding:
        return NamedSharding(self.mesh, spec)

    # Programs ------------------------------------------------------------------------------------
    def _shard(self, fn, in_specs, out_specs):
        if self.n_devices == 1:
            return fn
        return jax.shard_map(fn, mesh=self.mesh, in_specs=in_specs, out_specs=out_specs, check_vma=False)

    def _map_blocks(self, fn, *args):
        """fn over the leading block axis: direct call for one block, else `lax.map` (sequential)."""
        if self.blocks_per_device == 1:
            out = fn(*jax.tree.map(lambda x: x[0], args))
            return jax.tree.map(lambda x: x[None], out)
        return jax.lax.map(lambda a: fn(*a), args)

    def reset_fn(self):
        key = jax.random.PRNGKey(0)  # unused by the envs' reset (deterministic in the task)
        local = lambda tasks: self._map_blocks(lambda t: self.env.reset(key, t), tasks)  # noqa: E731
        return jax.jit(self._shard(local, P("batch"), P("batch")))

    def run_fn(self):
        """jit((state, actions) -> (state, (steps, n_blocks) summed rewards)), the state donated."""

        def local(state, actions):
            def body(state, a):
                state = self._map_blocks(self.env.step, state, a)
                return state, state.reward.sum(-1)

            return jax.lax.scan(body, state, actions)

        sharded = self._shard(local, (P("batch"), P(None, "batch")), (P("batch"), P(None, "batch")))
        return jax.jit(sharded, donate_argnums=0)

    def inputs(self):
        """(reset state, actions) placed on the mesh, ready for `run_fn`."""
        tasks = jax.device_put(self.tasks(), self.sharding(P("batch")))
        actions = jax.device_put(self.actions(), self.sharding(P(None, "batch")))
        return jax.block_until_ready(self.reset_fn()(tasks)), actions


class TimingTurn:
    """Orders the timed runs of worker processes that build and compile side by side.

    A mixed batch of many families (mixed:MT50: 50 programs) spends most of its wall-clock in serial
    host work per family (model build, reset compile, trace; ~10 s a family on the GPU host), which one
    process cannot overlap. `env_throughput.py --workers N` splits the families over N processes;
    each calls `wait()` once compiled, which returns when every worker has compiled (so no compile
    shares the host or the GPU's autotuner with a timed run) and the workers before it in `index`
    order have called `done()`: the timed runs never overlap. A worker that fails calls `fail()`,
    which makes the others' `wait()` raise instead of waiting for ever.

    Args:
      folder: an empty directory shared by the `count` workers (marker files).
      index: this worker's place in the timing order, 0 .. count - 1.
      count: the number of workers.
    """

    POLL_S = 0.2

    def __init__(self, folder: str, index: int, count: int):
        if not 0 <= index < count:
            raise ValueError(f"turn index {index} must be in [0, {count})")
        self.folder, self.index, self.count = Path(folder), index, count

    def _mark(self, kind: str, index: int) -> Path:
        return self.folder / f"{kind}-{index}"

    def wait(self) -> None:
        self._mark("compiled", self.index).touch()
        while True:
            failed = sorted(p.name for p in self.folder.glob("failed-*"))
            if failed:
                raise RuntimeError(f"worker(s) {', '.join(failed)} of this measurement failed; not timing")
            compiled = all(self._mark("compiled", i).exists() for i in range(self.count))
            if compiled and (self.index == 0 or self._mark("done", self.index - 1).exists()):
                return
            time.sleep(self.POLL_S)

    def done(self) -> None:
        self._mark("done", self.index).touch()

    def fail(self) -> None:
        self._mark("failed", self.index).touch()


def measure_programs(programs: list[SteppingProgram], repeats: int, compile_only: bool = False,
                     turn: TimingTurn | None = None) -> dict:
    """Compiles the programs' scans (traced one by one, XLA-compiled in parallel threads) and times
    running all of them back to back, `repeats` times after one warm-up; returns the timings (compile
    excluded from the step rates). Several programs measure a mixed batch with one program per
    family: the same device work as one mixed program, whose families' steps also run one after
    another, but compiled side by side.

    With `compile_only`, returns after the compile (trace/lower and compile times only): with JAX's
    persistent compilation cache on, this fills the cache for a later timed run. With `turn`, the
    warm-up and timed runs wait for this worker's turn (`TimingTurn`).
    """
    inputs = [program.inputs() for program in programs]
    t0 = time.perf_counter()
    lowered = [program.run_fn().lower(state, actions) for program, (state, actions) in zip(programs, inputs)]
    t1 = time.perf_counter()
    with concurrent.futures.ThreadPoolExecutor(len(lowered)) as pool:
        compiled = list(pool.map(lambda lo: lo.compile(), lowered))
    t2 = time.perf_counter()
    timings = {"trace_lower_s": t1 - t0, "compile_s": t2 - t1}
    if compile_only:
        return {"compile_only": True, **timings, "peak_memory_bytes": peak_memory_bytes()}

    states = [state for state, _ in inputs]

    def run_all():
        rewards = []
        for k, (fn, (_, actions)) in enumerate(zip(compiled, inputs)):
            states[k], reward = fn(states[k], actions)
            rewards.append(reward)
        return jax.block_until_ready(rewards)

    if turn is not None:
        turn.wait()
    run_all()  # warm-up
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        rewards = run_all()
        times.append(time.perf_counter() - t)
    if turn is not None:
        turn.done()
    if not all(np.isfinite(np.asarray(r)).all() for r in rewards):
        raise FloatingPointError("non-finite rewards")
    env_steps = sum(program.batch_size * program.steps for program in programs)
    return {
        **timings,
        "run_s": times,
        "env_steps_per_s": env_steps / float(np.median(times)),
        "env_steps_per_s_best": env_steps / min(times),
        "physics_steps_per_s": FRAME_SKIP * env_steps / float(np.median(times)),
        "peak_memory_bytes": peak_memory_bytes(),
    }


# ----------------------------------------------------------------------------- machine and memory
def peak_memory_bytes() -> int:
    """GPU: the device allocator's peak; CPU: this process's peak resident set (ru_maxrss)."""
    device = jax.devices()[0]
    if device.platform != "cpu":
        stats = device.memory_stats() or {}
        return int(stats.get("peak_bytes_in_use", 0))
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def load_average() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def cpu_model() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def machine_info() -> dict:
    """Date, host, CPU, accelerator and versions: recorded with every result file."""
    import mujoco

    try:
        from mujoco import mjx  # noqa: F401
        from importlib.metadata import version

        mjx_version = version("mujoco-mjx")
    except Exception:  # noqa: BLE001  (version lookup only)
        mjx_version = "?"
    device = jax.devices()[0]
    return {
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "host": platform.node(),
        "cpu": f"{cpu_model()} ({os.cpu_count()} cores)",
        "device": f"{device.platform}: {getattr(device, 'device_kind', '')} x{len(jax.devices())}",
        "python": platform.python_version(),
        "jax": jax.__version__,
        "mujoco": mujoco.__version__,
        "mujoco_mjx": mjx_version,
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
        # envs/warp_physics.py's benchmark switches, where set (unset: their defaults)
        "warp_switches": {var: os.environ[var] for var in warp_physics.SWITCHES if var in os.environ},
        "load_average": load_average(),
    }


# ----------------------------------------------------------------------------- subprocess workers
def run_worker(script: Path, spec: dict, timeout: float, extra_xla_flags: str = "", extra_env: dict | None = None) -> dict:
    """Runs `script --worker JSON` in a fresh process (own peak memory, own XLA flags, killable).

    `extra_env` adds to (or overrides) the process's environment. Returns the worker's result dict,
    or {"error": ...} on a timeout, crash or missing result.
    """
    env = {**os.environ, **(extra_env or {})}
    env["XLA_FLAGS"] = f"{env.get('XLA_FLAGS', '')} {extra_xla_flags}".strip()
    cmd = [sys.executable, str(script), "--worker", json.dumps(spec)]
    start = time.perf_counter()
    try:
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"timeout after {timeout:.0f} s", "wall_s": time.perf_counter() - start}
    for line in proc.stdout.splitlines()[::-1]:
        if line.startswith(RESULT_PREFIX):
            return json.loads(line[len(RESULT_PREFIX):])
    tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
    return {"error": f"exit {proc.returncode}: {' | '.join(tail)}", "wall_s": time.perf_counter() - start}


def emit_result(result: dict) -> None:
    """A worker's last stdout line, read back by `run_worker`."""
    print(RESULT_PREFIX + json.dumps(result), flush=True)
