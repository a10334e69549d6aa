"""Where an env step's device time goes, kernel by kernel: one profiled run of a stepping program.

Builds the program that env_throughput.py times (`common.SteppingProgram`: `--steps` env steps of
`--batch` envs of `--tasks` with the benchmarks' random actions, one jitted `lax.scan`; a mixed batch
stepped family by family or, with `--mixed-step union`, one physics call per union scene), runs it
once to compile and warm up, times one run, then runs it once more under `jax.profiler.trace` and
summarises the Perfetto trace per env step:

- per device of the trace (a `/device:...` process; on a GPU, CUPTI's kernel records): the kernels
  launched, the time they ran (`kernel_us`: the sum of their durations; `busy_us`: the union of their
  intervals, so overlapping streams count once) and the share of the traced run's wall-clock the
  device sat idle (`idle_share`): a launch-bound step has many short kernels and a large idle share;
- the kernels by name (`--top`), summed over the run: count per env step, total and mean duration,
  and their origin, "warp" (MuJoCo Warp's kernels: Warp names them `<key>_cuda_kernel_forward`),
  "copy" (memcpy / memset) or "xla" (XLA's fusions and library calls);
- the host's events by name (the busiest `--top`), which is all a trace holds where no device
  records were made (the CPU, or a GPU without CUPTI).

The summary is written to `--out` (JSON) and printed; `--trace-dir` keeps the trace itself
(`plugins/profile/<run>/perfetto_trace.json.gz`, viewable at ui.perfetto.dev).

Examples:
  python benchmarks/step_trace.py --tasks mixed:ML10 --batch 200 --steps 20 --impl warp --mixed-step union --out trace.json
  python benchmarks/step_trace.py --tasks push-v3 --batch 200 --steps 20 --impl warp --out trace.json
"""

from __future__ import annotations

import argparse
import collections
import gzip
import json
import sys
import tempfile
import time
from pathlib import Path

import common
import env_throughput
import jax

WARP_KERNEL_MARK = "_cuda_kernel_"  # Warp's CUDA kernels: <key>_cuda_kernel_forward / _backward
COPY_PREFIXES = ("memcpy", "memset")


def kernel_origin(name: str) -> str:
    """"warp", "copy" or "xla" for a device event's name (module docstring)."""
    if WARP_KERNEL_MARK in name:
        return "warp"
    if name.lower().startswith(COPY_PREFIXES):
        return "copy"
    return "xla"


def _union_length(intervals: list[tuple[float, float]]) -> float:
    """Total length covered by (start, end) intervals (overlaps counted once)."""
    total, end = 0.0, float("-inf")
    for start, stop in sorted(intervals):
        if stop <= end:
            continue
        total += stop - max(start, end)
        end = stop
    return total


def summarize(trace_events: list[dict], steps: int, wall_s: float, top: int = 25) -> dict:
    """The per-env-step summary of a Perfetto trace's events (module docstring).

    Args:
      trace_events: the trace's `traceEvents` (complete events "X" with `ts` and `dur` in us; metadata
        "M" events naming each `pid`'s process).
      steps: env steps the traced run made (the per-step figures divide by it).
      wall_s: the traced run's wall-clock (s).
      top: how many kernel and host event names to list.
    """
    if steps < 1:
        raise ValueError(f"steps must be >= 1; got {steps}")
    process = {e["pid"]: e["args"]["name"] for e in trace_events
               if e.get("ph") == "M" and e.get("name") == "process_name"}
    complete = [e for e in trace_events if e.get("ph") == "X" and "dur" in e]
    devices: dict[str, list[dict]] = collections.defaultdict(list)
    host = collections.Counter()
    host_count = collections.Counter()
    for e in complete:
        where = process.get(e.get("pid"), "")
        if where.startswith("/device:"):
            devices[where].append(e)
        else:
            host[e["name"]] += e["dur"]
            host_count[e["name"]] += 1
    wall_us = wall_s * 1e6
    per_device = {}
    for name, events in sorted(devices.items()):
        busy = _union_length([(e["ts"], e["ts"] + e["dur"]) for e in events])
        kernel_us = sum(e["dur"] for e in events)
        by_name = collections.defaultdict(lambda: [0, 0.0])
        by_origin = collections.defaultdict(lambda: [0, 0.0])
        for e in events:
            for table, key in ((by_name, e["name"]), (by_origin, kernel_origin(e["name"]))):
                table[key][0] += 1
                table[key][1] += e["dur"]
        ranked = sorted(by_name.items(), key=lambda item: -item[1][1])[:top]
        per_device[name] = {
            "kernels_per_step": len(events) / steps,
            "kernel_us_per_step": kernel_us / steps,
            "busy_us_per_step": busy / steps,
            "idle_share": max(0.0, 1.0 - busy / wall_us) if wall_us > 0 else None,
            "by_origin": {k: {"kernels_per_step": n / steps, "us_per_step": us / steps} for k, (n, us) in sorted(by_origin.items())},
            "top_kernels": [{"name": k, "origin": kernel_origin(k), "per_step": n / steps, "us_per_step": us / steps,
                             "mean_us": us / n} for k, (n, us) in ranked],
        }
    host_top = [{"name": k, "count": host_count[k], "us_per_step": us / steps} for k, us in host.most_common(top)]
    return {"steps": steps, "wall_us_per_step": wall_us / steps, "devices": per_device, "host_top": host_top}


def read_trace(trace_dir: Path) -> list[dict]:
    """The events of the one Perfetto trace `jax.profiler.trace(trace_dir, create_perfetto_trace=True)` wrote."""
    paths = sorted(trace_dir.glob("plugins/profile/*/perfetto_trace.json.gz"))
    if not paths:
        raise FileNotFoundError(f"no perfetto_trace.json.gz under {trace_dir}/plugins/profile")
    with gzip.open(paths[-1], "rt") as f:
        data = json.load(f)
    return data["traceEvents"] if isinstance(data, dict) else data


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog=__doc__.split("\n\n", 1)[1])
    p.add_argument("--tasks", default="push-v3", help="one task family, or a mix as env_throughput.py takes it (mixed:ML10, ...)")
    p.add_argument("--batch", type=int, default=200, help="envs (rounded up to a multiple of the families)")
    p.add_argument("--steps", type=int, default=20, help="env steps in the traced run")
    p.add_argument("--impl", default="auto", choices=common.envs.impls.CHOICES)
    p.add_argument("--mixed-step", default="per-family", choices=common.envs.task_sets.MIXED_STEPS,
                   help="how a mixed batch is stepped (envs.task_sets.MIXED_STEPS; auto: union under warp)")
    p.add_argument("--top", type=int, default=25, help="kernel and host event names listed")
    p.add_argument("--trace-dir", type=Path, help="keep the trace here (default: a temporary folder, deleted)")
    p.add_argument("--out", type=Path, help="write the summary here (JSON)")
    args = p.parse_args(argv)
    for option in ("batch", "steps", "top"):
        if getattr(args, option) < 1:
            raise SystemExit(f"--{option} must be >= 1; got {getattr(args, option)}")
    try:
        args.families = env_throughput.mixed_families(args.tasks)
    except (KeyError, ValueError) as error:
        raise SystemExit(f"--tasks: {error}") from None
    if args.mixed_step not in ("per-family", "auto") and len(args.families) < 2:
        raise SystemExit(f"--mixed-step {args.mixed_step} steps a mix of families; --tasks {args.tasks} is one")
    return args


def main(argv: list[str] | None = None) -> dict:
    args = parse_args(argv)
    impl = common.envs.impls.resolve(args.impl)
    mixed_step = common.envs.task_sets.resolve_mixed_step(args.mixed_step, impl, len(args.families))
    batch, block = env_throughput.plan(len(args.families), args.batch, 1, 0)
    program = common.SteppingProgram(args.families, batch, args.steps, 1, block, impl, mixed_step)
    state, actions = program.inputs()
    run = program.run_fn().lower(state, actions).compile()
    state, _ = jax.block_until_ready(run(state, actions))  # warm-up
    t = time.perf_counter()
    state, _ = jax.block_until_ready(run(state, actions))
    untraced_s = time.perf_counter() - t
    with tempfile.TemporaryDirectory() as scratch:
        trace_dir = args.trace_dir or Path(scratch)
        with jax.profiler.trace(str(trace_dir), create_perfetto_trace=True):
            t = time.perf_counter()
            jax.block_until_ready(run(state, actions))
            traced_s = time.perf_counter() - t
        summary = summarize(read_trace(trace_dir), args.steps, traced_s, args.top)
    result = {"machine": common.machine_info(), "command": " ".join(["benchmarks/step_trace.py", *(argv or sys.argv[1:])]),
              "tasks": args.tasks, "families": list(args.families), "batch": batch, "impl": impl, "mixed_step": mixed_step,
              "untraced_ms_per_step": 1e3 * untraced_s / args.steps, **summary}
    print(f"{args.tasks} x {batch} envs, impl {impl}, {mixed_step}: {result['untraced_ms_per_step']:.2f} ms per env step "
          f"untraced, {summary['wall_us_per_step'] / 1e3:.2f} traced")
    for name, device in summary["devices"].items():
        print(f"  {name}: {device['kernels_per_step']:.0f} kernels per step, {device['busy_us_per_step']:.0f} us busy, "
              f"idle {100 * device['idle_share']:.0f} %; " + ", ".join(
                  f"{k} {v['kernels_per_step']:.0f} kernels {v['us_per_step']:.0f} us" for k, v in device["by_origin"].items()))
        for k in device["top_kernels"][:10]:
            print(f"    {k['us_per_step']:8.1f} us/step {k['per_step']:6.1f}x {k['mean_us']:7.1f} us  [{k['origin']}] {k['name'][:90]}")
    if not summary["devices"]:
        print("  no device events in the trace (CPU, or no CUPTI); the host's busiest events:")
        for e in summary["host_top"][:10]:
            print(f"    {e['us_per_step']:8.1f} us/step {e['count']:6d}x  {e['name'][:90]}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=1))
    return result


if __name__ == "__main__":
    main()
