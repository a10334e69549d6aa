"""Env-steps/s of the real Meta-World against ours, per task, on this machine in the same run.

Both sides step the same tasks (ML1(task, seed=0) train tasks: env i gets task i % 50) with the same
random-action stream (`common.action_stream`, handed to Meta-World as a .npy file):

  Meta-World, 1 process       one env, `env.step` only (resets excluded), `--mw-steps` steps
  Meta-World, 1 per core      gymnasium `AsyncVectorEnv` with one worker process per core
  Meta-World, independent     one process per core, each stepping its own env with no
                              communication (the ceiling of any Meta-World sampler on these cores)
  ours                        `env_throughput`'s measurement at `--batch`, both cores: the best of
                              vmap (1 device) and sharded (2 host devices)

Meta-World runs in its own venv (metaworld 3.1.1 pins mujoco 3.3.0, which cannot share a venv with
mujoco-mjx): `--metaworld-venv` (default /work/mwref/venv). If that path holds no venv, it is created:
    python3.11 -m venv PATH && PATH/bin/pip install metaworld==3.1.1 mujoco==3.3.0 packaging

Example:
  python benchmarks/vs_metaworld.py --out /tmp/vs_mw.json
  python benchmarks/vs_metaworld.py --tasks push-v3,reach-v3 --batch 1024
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

DEFAULT_VENV = Path("/work/mwref/venv")
METAWORLD_PINS = ("metaworld==3.1.1", "mujoco==3.3.0", "packaging")


# ----------------------------------------------------------------------------- Meta-World side
def metaworld_worker(spec: dict) -> dict:
    """Runs inside the Meta-World venv: steps/s of one process and of an AsyncVectorEnv."""
    import gymnasium as gym
    import metaworld

    name, steps, n_proc = spec["task"], spec["steps"], spec["processes"]
    stream = np.load(spec["actions"])  # (streams, steps, 4)
    bench = metaworld.ML1(name, seed=spec["task_seed"])

    def make(i):
        def thunk():
            env = bench.train_classes[name]()
            env.set_task(bench.train_tasks[i % len(bench.train_tasks)])
            return env

        return thunk

    env = make(0)()
    env.reset(seed=0)
    elapsed = 0.0
    for t in range(steps):
        start = time.perf_counter()
        env.step(stream[0, t])
        elapsed += time.perf_counter() - start
    single = steps / elapsed

    vec = gym.vector.AsyncVectorEnv([make(i) for i in range(n_proc)])
    vec.reset(seed=0)
    actions = stream[np.arange(n_proc) % len(stream)]  # (n_proc, steps, 4)
    start = time.perf_counter()
    for t in range(steps):
        vec.step(actions[:, t])
    per_core = n_proc * steps / (time.perf_counter() - start)
    vec.close()

    # n_proc processes, each stepping its own env with no communication: Meta-World's ceiling on
    # n_proc cores (what a sampler with one independent env per core could reach).
    ctx = multiprocessing.get_context("fork")
    barrier, finished = ctx.Barrier(n_proc + 1), ctx.Queue()

    def step_alone(i):
        env = make(i)()
        env.reset(seed=0)
        barrier.wait()
        for t in range(steps):
            env.step(actions[i, t])
        finished.put(time.perf_counter())  # CLOCK_MONOTONIC: comparable across processes

    procs = [ctx.Process(target=step_alone, args=(i,)) for i in range(n_proc)]
    for proc in procs:
        proc.start()
    barrier.wait()
    start = time.perf_counter()
    last = max(finished.get() for _ in procs)
    for proc in procs:
        proc.join()
    independent = n_proc * steps / (last - start)
    return {"mw_1proc": single, "mw_per_core": per_core, "mw_independent": independent, "processes": n_proc}


def ensure_venv(venv: Path) -> Path:
    """The venv's python, creating the venv with Meta-World's pins if it does not exist."""
    python = venv / "bin" / "python"
    if not python.exists():
        print(f"creating the Meta-World venv at {venv} ...", flush=True)
        subprocess.run(["python3.11", "-m", "venv", str(venv)], check=True)
        subprocess.run([str(venv / "bin" / "pip"), "install", "-q", *METAWORLD_PINS], check=True)
    return python


def run_metaworld(python: Path, spec: dict, timeout: float) -> dict:
    proc = subprocess.run([str(python), __file__, "--mw-worker", json.dumps(spec)], capture_output=True, text=True, timeout=timeout)
    for line in proc.stdout.splitlines()[::-1]:
        if line.startswith("RESULT "):
            return json.loads(line[len("RESULT "):])
    return {"error": f"exit {proc.returncode}: {proc.stderr.strip().splitlines()[-1:]}"}


# ----------------------------------------------------------------------------- ours and the comparison
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 1)[1])
    parser.add_argument("--tasks", default="", help="comma-separated tasks (default: every task in envs.TASK_NAMES)")
    parser.add_argument("--metaworld-venv", type=Path, default=DEFAULT_VENV)
    parser.add_argument("--mw-steps", type=int, default=500, help="Meta-World steps per env (one episode: 500)")
    parser.add_argument("--processes", type=int, default=os.cpu_count(), help="Meta-World processes of the AsyncVectorEnv and the independent runs (default: one per core)")
    parser.add_argument("--batch", type=int, default=1024, help="our batch size")
    parser.add_argument("--steps", type=int, default=20, help="our env steps per timed scan")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--chunk", type=int, default=-1, help="our chunk size (default: env_throughput's)")
    parser.add_argument("--timeout", type=float, default=420.0, help="seconds per measurement")
    parser.add_argument("--out", type=Path)
    parser.add_argument("--mw-worker", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.mw_worker:
        print("RESULT " + json.dumps(metaworld_worker(json.loads(args.mw_worker))), flush=True)
        return

    import common
    import env_throughput

    tasks = [t for t in args.tasks.split(",") if t] or list(common.envs.TASK_NAMES)
    python = ensure_venv(args.metaworld_venv)
    mw_version = subprocess.run([str(python), "-c", "import metaworld, mujoco, gymnasium as g; print(metaworld.__version__ if hasattr(metaworld, '__version__') else '3.1.1', mujoco.__version__, g.__version__)"], capture_output=True, text=True).stdout.strip()
    rows, machine = [], None
    print(f"Meta-World (metaworld, mujoco, gymnasium): {mw_version}", flush=True)
    n = args.processes
    print(f"{'task':<24} {'MW 1proc':>9} {f'MW vec x{n}':>10} {f'MW indep x{n}':>12} {'ours vmap':>10} {'ours shard':>10} {'ours best':>10} {'/MW vec':>8} {'/MW best':>8}  load", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        actions_path = Path(tmp) / "actions.npy"
        np.save(actions_path, common.action_stream(args.mw_steps))
        for task in tasks:
            common.envs.registry.check_name(task)
            load = common.load_average()
            mw = run_metaworld(python, {"task": task, "steps": args.mw_steps, "processes": args.processes, "actions": str(actions_path), "task_seed": common.TASK_SEED}, args.timeout)
            ours = {}
            for variant, n_devices in (("vmap", 1), ("sharded", args.processes)):
                spec = {"families": [task], "requested_batch": args.batch, "chunk": args.chunk, "devices": n_devices, "steps": args.steps, "repeats": args.repeats}
                flags = f"--xla_force_host_platform_device_count={n_devices}" if n_devices > 1 else ""
                result = common.run_worker(Path(env_throughput.__file__), spec, args.timeout, flags)
                machine = result.pop("machine", machine)
                ours[variant] = result
            rates = {v: r.get("env_steps_per_s", float("nan")) for v, r in ours.items()}
            best = max(rates.values())
            mw_rates = {k: mw.get(k, float("nan")) for k in ("mw_1proc", "mw_per_core", "mw_independent")}
            mw_best = max(mw_rates.values())
            row = {"task": task, "metaworld": mw, "ours": ours, "ours_best": best, "ratio_vs_mw_per_core": best / mw_rates["mw_per_core"], "ratio_vs_mw_best": best / mw_best, "load_before": load}
            rows.append(row)
            print(f"{task:<24} {mw_rates['mw_1proc']:9.0f} {mw_rates['mw_per_core']:10.0f} {mw_rates['mw_independent']:12.0f} {rates['vmap']:10.0f} {rates['sharded']:10.0f} {best:10.0f} "
                  f"{row['ratio_vs_mw_per_core']:8.2f} {row['ratio_vs_mw_best']:8.2f}  {load}" + (f"  {mw['error']}" if "error" in mw else ""), flush=True)
            if args.out:
                args.out.write_text(json.dumps({"machine": machine, "metaworld_versions": mw_version, "command": " ".join(sys.argv), "batch": args.batch, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
