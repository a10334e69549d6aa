"""The MAML-PPO ablation of benchmarks/RESULTS.md §11: the paper's settings, each change alone, all.

Every (task, arm, seed) job meta-trains on `ML1:<task>` (goal hidden) for the same env-step budget
and is then meta-tested on Meta-World's 50 test goals of the task (`evaluate --variants 50`, K fresh-
data adaptation steps, no PPO baseline). Jobs run `--jobs` at a time, each pinned to its own
`--cores-per-job` cores (`taskset`) and splitting its meta-batch over that many host devices; a job
whose eval.json exists is skipped and a job with checkpoints but no eval resumes, so the sweep can be
spread over several calls (e.g. 10-minute GPU-machine calls on its 16 cores) with `--time-budget`.

    python benchmarks/maml_ablation.py run --out runs/ablation --tasks reach-v3 --seeds 0 1 2 --jobs 1
    python benchmarks/maml_ablation.py summarize --out runs/ablation      # -> table.md, summary.json

Arms (options after `train --preset paper`; "all" is every change together):
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
# The run size of the trainer's default (ML1, 10 tasks x 4 episodes x 150 steps, before and after
# adaptation: 12 000 env steps per meta-iteration); `--preset paper` + SIZE + "all" is the default
# config (tests/test_train_config.py checks both).
SIZE = ["--meta-batch-size", "10", "--episodes-per-task", "4", "--horizon", "150"]
CHANGES = {
    "inner": ["--inner-lr", "0.1", "--ppo-epochs", "1", "--inner-clip", "0"],
    "outer": ["--outer-step", "trpo"],
    "norm": ["--normalize-obs", "--output-init-scale", "0.01"],
    "baseline": ["--baseline", "linear_std"],
    "std": ["--init-log-std", "-0.7"],
}
ALL = [a for change in CHANGES.values() for a in change]
ARMS = {"paper": [], **CHANGES, "all": ALL}
# Variations of "all" (the search for the default configuration; not part of the ablation table).
VARIANTS = {
    "all-e10": ALL + ["--episodes-per-task", "10"],
    "all-holdout": ALL + ["--baseline-holdout"],
    "all-std03": ALL + ["--init-log-std", "-1.2"],
    "all-adam": [a for k, c in CHANGES.items() if k != "outer" for a in c],
    "all-ppo5": ALL + ["--outer-step", "ppo", "--outer-epochs", "5", "--outer-lr", "0.001", "--outer-kl-stop", "0.02"],
    "all-kl": ALL + ["--inner-step", "kl", "--inner-kl-target", "0.05"],
    "all-metasgd": ALL + ["--learn-inner-lr"],
    "all-k2": ALL + ["--adapt-steps", "2"],
    "all-time": ALL + ["--baseline", "time"],
    "all-lr03": ALL + ["--inner-lr", "0.3"],
}
ARMS.update(VARIANTS)
ARM_HELP = {
    "paper": "the seed paper's Table I (train --preset paper)",
    "inner": "inner step: lr 0.1, one SGD step on the unclipped surrogate (ProMP / garage / learn2learn)",
    "outer": "outer step: TRPO, KL 0.01, CG through the inner update, line search",
    "norm": "observation standardisation + mean head initialised at 0.01 scale",
    "baseline": "linear baseline on standardised features, ridge 0.1 x samples",
    "std": "initial action std 0.5 (log-std -0.7) instead of 1",
    "all": "every change above together",
    **{name: "a variation of all" for name in VARIANTS},
}
__doc__ += "\n".join(f"  {name:<11} {ARM_HELP[name]}: {' '.join(args) or '(none)'}" for name, args in ARMS.items()) + "\n"


def job_dir(out: Path, task: str, arm: str, seed: int) -> Path:
    return out / task / arm / f"seed{seed}"


def run_job(out: Path, task: str, arm: str, seed: int, slot: list[int] | str, args) -> dict:
    """Trains (or resumes) one job and evaluates it in its slot (a list of cores to pin a CPU job to,
    or "gpu"); returns a status line's fields."""
    run = job_dir(out, task, arm, seed)
    if (run / "eval" / "eval.json").exists():
        return {"job": str(run), "status": "done before"}
    cores = [] if slot == "gpu" else slot
    pin = ["taskset", "-c", ",".join(map(str, cores))] if cores else []
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    if slot == "gpu":  # several jobs share the GPU
        env["XLA_PYTHON_CLIENT_MEM_FRACTION"] = f"{0.8 / max(args.gpu_jobs, 1):.3f}"
    else:
        env["JAX_PLATFORMS"] = "cpu"
    resume = ["--resume"] if (run / "checkpoints").exists() else []
    train = [*pin, sys.executable, "-m", "mjx_maml.train", "--preset", "paper", *SIZE, *ARMS[arm],
             "--task-set", f"ML1:{task}", "--seed", str(seed), "--iterations", str(args.iterations),
             "--checkpoint-every", "10", "--out-dir", str(run), "--cpu-devices", str(len(cores) or 1), *resume]
    evaluate = [*pin, sys.executable, "-m", "mjx_maml.evaluate", "--run-dir", str(run), "--variants", str(args.eval_variants),
                "--adapt-steps", str(args.adapt_steps), "--report-steps", "0", "1", str(args.adapt_steps), "--no-baseline",
                "--seed", str(seed)]
    run.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    for name, cmd in (("train", train), ("evaluate", evaluate)):
        left = args.deadline - time.time()
        if left < 30:
            return {"job": str(run), "status": f"out of time before {name}"}
        with open(run.parent / f"seed{seed}.{name}.log", "a") as log:
            try:
                proc = subprocess.run(cmd, cwd=REPO, env=env, stdout=log, stderr=subprocess.STDOUT, timeout=left)
            except subprocess.TimeoutExpired:
                return {"job": str(run), "status": f"{name} stopped at the time budget (resumable)"}
        if proc.returncode != 0:
            return {"job": str(run), "status": f"{name} failed ({proc.returncode}); see {log.name}"}
    return {"job": str(run), "status": "done", "seconds": round(time.perf_counter() - t0, 1)}


def run(args) -> None:
    args.deadline = time.time() + args.time_budget if args.time_budget else math.inf
    # Seed-major: the first jobs of every arm compile its programs, later seeds load them from the cache.
    jobs = [(t, a, s) for s in args.seeds for t in args.tasks for a in args.arms]
    per = args.cores_per_job
    free: list = ["gpu"] * args.gpu_jobs
    free += [list(range(i * per, (i + 1) * per)) for i in range(args.jobs)] if per else [[] for _ in range(args.jobs)]
    slots = len(free)
    with concurrent.futures.ThreadPoolExecutor(slots) as pool:
        pending = {}
        for job in jobs:
            while len(pending) >= slots:
                done, _ = concurrent.futures.wait(pending, return_when=concurrent.futures.FIRST_COMPLETED)
                for f in done:
                    free.append(pending.pop(f))
                    print(json.dumps(f.result()), flush=True)
            cores = free.pop(0)
            pending[pool.submit(run_job, args.out, *job, cores, args)] = cores
        for f in concurrent.futures.as_completed(pending):
            print(json.dumps(f.result()), flush=True)


def seed_result(run: Path) -> dict | None:
    """One finished job's numbers: meta-test success at k = 0, 1, K, training diagnostics, wall-clock."""
    try:
        result = json.loads((run / "eval" / "eval.json").read_text())
        metrics = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    except (OSError, json.JSONDecodeError):
        return None
    maml = result["maml"]
    success = {k: e["mean"] for k, e in zip(maml["steps"], maml["success"]["all"])}
    last = metrics[-10:]
    mean = lambda key: sum(m.get(key, math.nan) for m in last) / len(last)  # noqa: E731
    return {
        "success": success,
        "env_steps": metrics[-1]["env_steps"],
        "iterations": len(metrics),
        "train_s": sum(m["time/iteration_s"] for m in metrics),
        "eval_s": result["wall_clock"]["total_s"],
        "inner_kl": mean("inner_kl"),
        "outer_kl": mean("outer_kl"),
        "train_gap_success": mean("gap_success"),
    }


def t_interval(values: list[float]) -> tuple[float, float, float]:
    """Mean and 95 % Student-t interval over seeds (NaN bounds for one seed)."""
    from scipy import stats

    n = len(values)
    mean = sum(values) / n
    if n < 2:
        return mean, math.nan, math.nan
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    half = float(stats.t.ppf(0.975, n - 1)) * sd / math.sqrt(n)
    return mean, mean - half, mean + half


def nan_to_none(x):
    """`x` with every NaN (the interval bounds of one seed) as None, so the JSON is standard."""
    if isinstance(x, dict):
        return {k: nan_to_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [nan_to_none(v) for v in x]
    return None if isinstance(x, float) and math.isnan(x) else x


def summarize(args) -> None:
    rows, table = {}, []
    for task_dir in sorted(p for p in args.out.iterdir() if p.is_dir()):
        for arm in ARMS:
            seeds = [r for r in (seed_result(p) for p in sorted((task_dir / arm).glob("seed*")) if p.is_dir()) if r]
            if not seeds:
                continue
            k_max = max(seeds[0]["success"])
            # success rates: the t-interval over seeds, clipped to [0, 100]
            cell = lambda k: tuple(min(max(v, 0.0), 100.0) for v in t_interval([100 * s["success"][k] for s in seeds]))  # noqa: E731
            avg = lambda key: sum(s[key] for s in seeds) / len(seeds)  # noqa: E731
            gap = t_interval([100 * (s["success"][1] - s["success"][0]) for s in seeds])
            rows[f"{task_dir.name}/{arm}"] = {"seeds": seeds, "k0": cell(0), "k1": cell(1), f"k{k_max}": cell(k_max), "gap1": gap}
            fmt = lambda m: f"{m[0]:.1f} [{m[1]:.1f}, {m[2]:.1f}]" if not math.isnan(m[1]) else f"{m[0]:.1f}"  # noqa: E731
            per_seed = lambda k: "/".join(f"{100 * s['success'][k]:.0f}" for s in seeds)  # noqa: E731
            table.append(
                f"| {task_dir.name} | {arm} | {len(seeds)} | {fmt(cell(0))} | {fmt(cell(1))} ({per_seed(1)}) "
                f"| {fmt(cell(k_max))} ({per_seed(k_max)}) | {fmt(gap)} "
                f"| {avg('inner_kl'):.1e} | {avg('outer_kl'):.1e} | {avg('env_steps') / 1e6:.2f} M "
                f"| {avg('train_s') / 60:.1f} + {avg('eval_s') / 60:.1f} |"
            )
    header = (
        "| task | arm | seeds | success k=0 % | k=1 % (per seed) | k=K % (per seed) | gap k=1 - k=0 (points) | inner KL | outer KL | env steps | train + eval min |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|"
    )
    (args.out / "table.md").write_text(header + "\n" + "\n".join(table) + "\n")
    (args.out / "summary.json").write_text(json.dumps(nan_to_none(rows), indent=1, allow_nan=False))
    print(header + "\n" + "\n".join(table))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog=__doc__.split("\n\n", 1)[1])
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="train and evaluate every (task, arm, seed) job not done yet")
    r.add_argument("--out", type=Path, required=True)
    r.add_argument("--tasks", nargs="+", default=["reach-v3", "push-v3"])
    r.add_argument("--arms", nargs="+", default=list(ARMS), choices=list(ARMS))
    r.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    r.add_argument("--iterations", type=int, default=80, help="meta-iterations per job (12 000 env steps each; 80: 0.96 M)")
    r.add_argument("--adapt-steps", type=int, default=5, help="K, fresh-data adaptation steps at meta-test")
    r.add_argument("--jobs", type=int, default=1, help="CPU jobs at a time")
    r.add_argument("--gpu-jobs", type=int, default=0, help="jobs at a time on the GPU, besides the CPU jobs")
    r.add_argument("--eval-variants", type=int, default=50, help="test goals per task at meta-test (50: all of Meta-World's)")
    r.add_argument("--cores-per-job", type=int, default=0, help="pin each job to this many cores (0: no pinning, 1 device)")
    r.add_argument("--time-budget", type=float, default=0, help="seconds; jobs stop (resumably) at the budget (0: none)")
    s = sub.add_parser("summarize", help="the table of every finished job")
    s.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    if args.command == "summarize" and not args.out.is_dir():
        parser.error(f"--out {args.out}: no such directory (the --out of an earlier `run`)")
    run(args) if args.command == "run" else summarize(args)


if __name__ == "__main__":
    main()
