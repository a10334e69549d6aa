"""Env-step throughput of the MJX Meta-World envs: per task and for a mixed batch of all families.

Each measurement is one jitted `lax.scan` of `--steps` steps of `envs.VectorEnv.step` with the
benchmarks' random-action stream (uniform in [-1, 1], see `common.action_stream`), run in its own
subprocess (so peak memory is per measurement and a hang is killed after `--timeout`):

  vmap     one device; the batch is one `vmap` (or, with --chunk, `lax.map` over vmapped chunks)
  sharded  `--devices` host CPU devices (the subprocess gets
           XLA_FLAGS=--xla_force_host_platform_device_count=N); the batch axis is sharded over a 1-D
           mesh (`NamedSharding` + `shard_map`), each device running the vmap variant on its share.
           On a GPU machine it uses that many GPUs, if present.
  per-family  a mixed batch as one program per family (each the vmap variant on its family's
           share), run one after another: the device work of the mixed program, whose families'
           steps also run one after another, with the families compiled side by side in threads
           (a 10-family program's compile grows with its families: RESULTS.md §7). With
           `--workers N` the families are split over N processes that build, trace and compile side
           by side (~10 s of serial host work per family otherwise: mixed:MT50 would not fit one
           10-minute device call) and then time their programs one after another
           (`common.TimingTurn`), so the timed device work is the same; the row sums their times.
  union    the vmap variant with each block an `envs.union.UnionVectorEnv`: a mixed batch stepped
           one physics call per union scene (envs/union.py) instead of one per family;
           union-elliptic: one union per table, every family on the elliptic cone.

Reported: env-steps/s (median and best of `--repeats` timed runs after one warm-up run), physics
steps/s (x5 substeps), trace+lower and XLA compile time (excluded from the rates), peak memory
(ru_maxrss on CPU, the allocator's peak on GPU). A mixed batch (`mixed`: every family of
`envs.TASK_NAMES`; `mixed:ML10` etc.: a benchmark's meta-train families) has the same number of envs
per family; batch sizes are rounded up to a multiple of
(families x devices) and, when chunked, of the chunk; the table shows the size actually run.
On CPU the per-device batch is stepped in `lax.map` chunks of 128 envs by default (`--chunk`):
split over host devices, one vmap of 256 envs per device deadlocks XLA:CPU (RESULTS.md §1).

Examples:
  python benchmarks/env_throughput.py --out /tmp/cpu.json
  python benchmarks/env_throughput.py --tasks mixed --batch-sizes 448,512,1024,4096 --variants vmap
  python benchmarks/env_throughput.py --tasks mixed:ML10 --batch-sizes 8192,32768,131072 --variants vmap --steps 100
  python benchmarks/env_throughput.py --tasks mixed:ML10 --batch-sizes 131072 --variants per-family
  python benchmarks/env_throughput.py --tasks mixed:MT50 --batch-sizes 65536 --variants per-family --workers 8
"""

from __future__ import annotations

import argparse
import concurrent.futures
import itertools
import json
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

import common

MIXED = "mixed"
# Named mixed batches: "mixed" (every family), "mixed:ML10" / "mixed:ML45" / "mixed:PAPER" (a
# benchmark's meta-train families, what the trainer steps), "mixed:MT50" (a multi-task benchmark's
# families), "mixed:reach-v3+push-v3" (the families listed).
_SETS = common.envs.task_sets
BENCHMARK_MIXES = {
    "ML10": _SETS.ML10_TRAIN, "ML25": _SETS.ML25_TRAIN, "ML45": _SETS.ML45_TRAIN, "PAPER": _SETS.PAPER_TRAIN,
    "MT10": _SETS.MT10, "MT25": _SETS.MT25, "MT50": _SETS.MT50,
}


def mixed_families(token: str) -> tuple[str, ...]:
    """The families of a `--tasks` token: one task name, or a mixed batch (see BENCHMARK_MIXES).

    Raises:
      ValueError: for an unknown task name or mix.
    """
    if token == MIXED:
        return tuple(common.envs.TASK_NAMES)
    if not token.startswith(MIXED + ":"):
        return (common.envs.registry.check_name(token),)
    name = token[len(MIXED) + 1 :]
    families = BENCHMARK_MIXES[name] if name in BENCHMARK_MIXES else tuple(name.split("+"))
    if name not in BENCHMARK_MIXES and len(families) < 2:
        raise ValueError(f"unknown mix {token!r}; allowed: {MIXED}, " + ", ".join(f"{MIXED}:{k}" for k in BENCHMARK_MIXES) + f", {MIXED}:task+task+...")
    return tuple(common.envs.registry.check_name(f) for f in families)
# Envs per lax.map chunk and device on CPU. Split over several host devices, XLA:CPU (jax 0.10.2)
# deadlocks executing the scanned step of one vmap over 256 envs per device (on one device `envs`'
# XLA flags fix the same deadlock at >= 448 envs; RESULTS.md §1); chunks of 128 run at any size.
CPU_CHUNK = 128
AUTO = -1
VARIANTS = ("vmap", "sharded", "per-family", "union", "union-elliptic")


def plan(n_families: int, requested: int, n_devices: int, chunk: int) -> tuple[int, int]:
    """(batch size actually run, block size) for a requested batch: see the module docstring."""
    unit = n_families * n_devices
    batch = math.ceil(requested / unit) * unit
    local = batch // n_devices
    if chunk and local > chunk:
        block = math.ceil(chunk / n_families) * n_families
        return math.ceil(local / block) * block * n_devices, block
    return batch, local


def resolve_chunk(chunk: int, platform: str) -> int:
    """--chunk auto: CPU_CHUNK on CPU, no chunking on accelerators."""
    return (CPU_CHUNK if platform == "cpu" else 0) if chunk == AUTO else chunk


def worker(spec: dict) -> dict:
    """Runs one measurement in this process (called through `--worker`)."""
    import jax

    n_devices = spec["devices"]
    if len(jax.devices()) < n_devices:
        return {"error": f"needs {n_devices} devices; {jax.devices()[0].platform} has {len(jax.devices())}"}
    families = tuple(spec["families"])
    chunk = resolve_chunk(spec["chunk"], jax.devices()[0].platform)
    impl = common.envs.impls.resolve(spec.get("impl", "jax"))
    load_before = common.load_average()
    if spec.get("per_family"):
        per_family, block = plan(1, math.ceil(spec["requested_batch"] / len(families)), 1, chunk)
        programs = [common.SteppingProgram((family,), per_family, spec["steps"], 1, block, impl) for family in families]
        batch = per_family * len(families)
    else:
        batch, block = plan(len(families), spec["requested_batch"], n_devices, chunk)
        programs = [common.SteppingProgram(families, batch, spec["steps"], n_devices, block, impl, spec.get("mixed_step", "per-family"))]
    turn = common.TimingTurn(*spec["turn"]) if spec.get("turn") else None
    try:
        result = common.measure_programs(programs, spec["repeats"], spec.get("compile_only", False), turn)
    except Exception:
        if turn is not None:
            turn.fail()
        raise
    return {**result, "impl": impl, "batch": batch, "block": block, "load_before": load_before, "load_after": common.load_average(), "machine": common.machine_info()}


def split_families(families: tuple[str, ...], workers: int) -> list[tuple[str, ...]]:
    """`families` in at most `workers` contiguous groups whose sizes differ by at most one."""
    n = min(workers, len(families))
    bounds = [round(i * len(families) / n) for i in range(n + 1)]
    return [families[a:b] for a, b in itertools.pairwise(bounds)]


def run_per_family_workers(spec: dict, workers: int, timeout: float) -> dict:
    """One per-family measurement over `workers` processes (see the module docstring): each gets a
    contiguous group of the families, the same envs per family as one process would run, and its
    turn; returns one result whose timed runs are the sums of the groups' (repeat by repeat)."""
    families = tuple(spec["families"])
    per_family = math.ceil(spec["requested_batch"] / len(families))
    groups = split_families(families, workers)
    with tempfile.TemporaryDirectory(prefix="env_throughput_turns_") as folder, \
            concurrent.futures.ThreadPoolExecutor(len(groups)) as pool:
        def run(index: int) -> dict:
            group_spec = {**spec, "families": groups[index], "requested_batch": per_family * len(groups[index]),
                          "turn": [folder, index, len(groups)]}
            # several processes share the GPU: none may preallocate most of its memory
            return common.run_worker(Path(__file__), group_spec, timeout, extra_env={"XLA_PYTHON_CLIENT_PREALLOCATE": "false"})
        results = list(pool.map(run, range(len(groups))))
    errors = [f"group {i} ({', '.join(g)}): {r['error']}" for i, (g, r) in enumerate(zip(groups, results)) if "error" in r]
    if errors:
        return {"error": "; ".join(errors)[:600], "groups": results}
    combined = {
        "impl": results[0]["impl"], "batch": sum(r["batch"] for r in results), "block": results[0]["block"],
        "workers": len(groups), "trace_lower_s": max(r["trace_lower_s"] for r in results),
        "compile_s": max(r["compile_s"] for r in results),
        # the processes hold their GPU memory at the same time
        "peak_memory_bytes": sum(r["peak_memory_bytes"] for r in results),
        "load_before": results[0]["load_before"], "load_after": results[-1]["load_after"], "machine": results[0]["machine"],
        "groups": [{"families": list(g), **{k: r[k] for k in ("batch", "trace_lower_s", "compile_s", "peak_memory_bytes")},
                    **({"run_s": r["run_s"]} if "run_s" in r else {})} for g, r in zip(groups, results)],
    }
    if spec.get("compile_only"):
        return {**combined, "compile_only": True}
    times = [sum(ts) for ts in zip(*(r["run_s"] for r in results))]
    env_steps = combined["batch"] * spec["steps"]
    return {
        **combined, "run_s": times, "env_steps_per_s": env_steps / statistics.median(times),
        "env_steps_per_s_best": env_steps / min(times), "physics_steps_per_s": common.FRAME_SKIP * env_steps / statistics.median(times),
    }


def fmt_row(row: dict) -> str:
    if "error" in row:
        rate = f"{'-':>12} {'-':>12} {'-':>9} {'-':>8} {'-':>8}  {row['error']}"
    elif row.get("compile_only"):
        rate = f"{'-':>12} {'-':>12} {row['compile_s']:9.1f} {'-':>8} {row['block']:8d}  compile only"
    else:
        rate = (
            f"{row['env_steps_per_s']:12.0f} {row['physics_steps_per_s']:12.0f} {row['compile_s']:9.1f} "
            f"{row['peak_memory_bytes'] / 2**20:8.0f} {row['block']:8d}  load {row['load_before']}"
        )
    return f"{row['task']:<24} {row['variant']:<10} {row['batch']:>7} {rate}"


HEADER = f"{'task':<24} {'variant':<10} {'batch':>7} {'env-steps/s':>12} {'phys-steps/s':>12} {'compile_s':>9} {'peak_MB':>8} {'chunk':>8}"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 1)[1])
    parser.add_argument("--tasks", default=",".join((*common.envs.TASK_NAMES, MIXED)), help=f"comma-separated task names and/or mixed batches: '{MIXED}' (every family), " + ", ".join(f"'{MIXED}:{k}'" for k in BENCHMARK_MIXES) + f", '{MIXED}:a+b' (default: every task and mixed)")
    parser.add_argument("--batch-sizes", default="1,4,16,64,256,1024,4096", help="comma-separated batch sizes")
    parser.add_argument("--variants", default="vmap,sharded", help=f"comma-separated: {', '.join(VARIANTS)}")
    parser.add_argument("--devices", type=int, default=2, help="devices of the sharded variant (CPU: host devices)")
    parser.add_argument("--chunk", type=int, default=AUTO, help=f"envs per lax.map chunk per device (0: whole batch in one vmap; default: {CPU_CHUNK} on CPU, 0 on GPU)")
    parser.add_argument("--steps", type=int, default=50, help="env steps per timed scan")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per measurement (after one warm-up)")
    parser.add_argument("--timeout", type=float, default=420.0, help="seconds per measurement before its process is killed")
    parser.add_argument("--compile-only", action="store_true", help="compile each measurement's program and stop (fills JAX's persistent compilation cache when JAX_COMPILATION_CACHE_DIR is set; see gpu_session.sh)")
    parser.add_argument("--impl", choices=common.envs.impls.CHOICES, default="auto", help="the envs' physics: jax (MJX), warp (MuJoCo Warp) or auto (warp on a GPU with warp-lang, else jax); each row records the one used")
    parser.add_argument("--workers", type=int, default=1, help="per-family variant only: processes that build and compile the families side by side, then time one after another (default 1)")
    parser.add_argument("--out", type=Path, help="write all results as JSON here")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.worker:
        spec = json.loads(args.worker)
        try:
            common.emit_result(worker(spec))
        except Exception as err:  # noqa: BLE001  (reported to the parent as a row)
            common.emit_result({"error": f"{type(err).__name__}: {err}"[:300]})
        return

    tasks = [t.strip() for t in args.tasks.split(",") if t.strip()]
    try:
        task_families = {t: mixed_families(t) for t in tasks}
    except ValueError as err:
        parser.error(str(err))
    sizes = [int(b) for b in args.batch_sizes.split(",")]
    variants = [v.strip() for v in args.variants.split(",")]
    if set(variants) - set(VARIANTS):
        parser.error(f"unknown variant in {variants}; allowed: {', '.join(VARIANTS)}")
    if args.workers < 1:
        parser.error(f"--workers {args.workers}: must be >= 1")
    if args.workers > 1 and variants != ["per-family"]:
        parser.error(f"--workers {args.workers} applies to --variants per-family only (got {','.join(variants)})")

    rows, machine = [], None
    print(HEADER, flush=True)
    for task in tasks:
        families = task_families[task]
        for variant in variants:
            n_devices = args.devices if variant == "sharded" else 1
            flags = f"--xla_force_host_platform_device_count={n_devices}" if variant == "sharded" else ""
            for requested in sizes:
                spec = {
                    "families": families, "requested_batch": requested, "chunk": args.chunk, "devices": n_devices, "steps": args.steps,
                    "repeats": args.repeats, "compile_only": args.compile_only, "per_family": variant == "per-family",
                    "impl": args.impl, "mixed_step": variant if variant.startswith("union") else "per-family",
                }
                start = time.perf_counter()
                if spec["per_family"] and args.workers > 1:
                    result = run_per_family_workers(spec, args.workers, args.timeout)
                else:
                    result = common.run_worker(Path(__file__), spec, args.timeout, flags)
                machine = result.pop("machine", machine)
                row = {"task": task, "variant": variant, "batch": requested, "block": 0, **spec, **result, "wall_s": time.perf_counter() - start}
                rows.append(row)
                print(fmt_row(row), flush=True)
                if args.out:
                    args.out.write_text(json.dumps({"machine": machine, "command": " ".join(sys.argv), "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
