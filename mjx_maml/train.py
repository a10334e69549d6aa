"""`python -m mjx_maml.train`: meta-train a meta-RL algorithm (MAML-PPO) on a Meta-World task set.

Writes, under --out-dir: `config.json`, `metrics.jsonl` (one JSON line per meta-iteration),
TensorBoard events in `tb/`, and orbax checkpoints in `checkpoints/` every --checkpoint-every
iterations and at the end. `--resume` restores the newest checkpoint, truncates metrics.jsonl to
its iteration and continues; with the same config the metrics match an uninterrupted run exactly
(keys under `time/` are host wall-clock measurements and naturally differ). A resume without --preset
takes every option it is not given from the saved config.json, except this call's own (`PER_CALL_FIELDS`).

Failure modes (messages on stderr as `mjx_maml.train: error: ...`; exit codes in `mjx_maml.cli`):

- Before anything heavy is imported or computed: a config value out of range or not finite, an
  --out-dir that is a file, lies under a file or is not writable, an --out-dir that already holds a
  run (without --resume), or a --resume whose config differs from the saved run's in a field that
  changes the numbers (each such field named, nested ones dotted: `maml.outer_lr: saved 0.01, now
  0.003`): exit code 2.
- A resume with nothing left to do (--iterations at most the newest checkpoint's iteration) says so
  and exits 0 without touching any file.
- A resume restores the newest readable checkpoint: a newer one that cannot be read (a file
  truncated, deleted or overwritten) is named in a one-line warning and set aside as
  `checkpoints/<step>.unreadable`, and the run continues from the one before it (orbax keeps two);
  it prints `resumed from checkpoint N (iteration N of M)`. If none is readable: exit code 2.
- Every iteration, the metrics (host copies, fetched anyway) and the new train state (a jitted
  finiteness check of its floating-point leaves: params, step sizes, optimiser state and observation
  statistics) must be finite. The first NaN or infinity stops the run before that iteration's
  metrics line or checkpoint is written, with `iteration N: <quantity> is nan; ...` naming the
  newest checkpoint (the last good one): exit code 1. metrics.jsonl therefore stays strict JSON
  (written with allow_nan=False).
- A run ends with a `done: ...` line on stdout: iterations, the last iteration's post- and
  pre-adaptation success and return, and where the outputs are.

Heavy modules (JAX, the envs, orbax, TensorBoard) are imported only after the arguments are
parsed, so `--help` answers at once.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import sys
import time
from pathlib import Path
from typing import Any, Literal

import tyro

from mjx_maml import cli, runs
from mjx_maml.agents.maml_config import PRESETS, MAMLConfig
from mjx_maml.checkpoint import finalised_steps
from mjx_maml.extensions import import_modules
from mjx_maml.outputs import atomic_write_text, prepare_output_dir
from mjx_maml.validation import check_finite_fields, non_finite_items

PROG = "mjx_maml.train"
DESCRIPTION = (
    "Meta-train a meta-RL algorithm (MAML-PPO by default) on a task set; outputs in --out-dir.\n\n"
    + cli.task_sets_help()
    + "\n\nAlgorithms (--algorithm): maml (MAML-PPO, built in); others registered by the modules in --imports"
    + "\n\n" + cli.listing("Presets (--preset NAME: the algorithm settings; options given beside it override single ones)",
                           {name: summary for name, (summary, _) in PRESETS.items()})
)

# Settings that do not change the numbers of a run; every other field must match on --resume.
# The device layout does not change the numbers either: the meta-batch splits the same way over any
# device count (see mjx_maml.agents.maml). `imports` only registers extensions (a resume imports the
# saved ones again).
RESUMABLE_FIELDS = (
    "iterations", "checkpoint_every", "time_budget", "out_dir", "resume", "imports",
    "devices", "cpu_devices", "coordinator_address", "num_processes", "process_id",
)


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Meta-training run.

    Attributes:
      task_set: the task set (listed above): "ML1:<task>", "MT1:<task>", "ML10", "MT10", "PAPER", "ML25",
        "MT25", "ML45", "MT50".
      algorithm: the registered algorithm to train (`mjx_maml.learner`); its settings are the field
        of the same name ("maml": --meta-batch-size, --inner-lr, ...) or the one its registration
        names (`Algorithm.settings_field`).
      imports: modules to import first (space separated), which register extra task families, task
        sets or algorithms (e.g. examples.battery_removal); recorded in config.json.
      seed: seeds the policy init, task sampling, rollouts and the task set's variants.
      iterations: total meta-iterations (a resumed run continues up to this count).
      checkpoint_every: save a checkpoint every this many iterations (and after the last).
      time_budget: wall-clock seconds for this call (0: none): no iteration starts that would end
        past it by the last one's duration, a checkpoint is saved where it stops, and --resume
        continues (for long runs in capped calls, e.g. 10-minute GPU-machine calls). Counted
        from the start of training (compile included); at least one iteration runs per call.
      out_dir: run directory.
      resume: continue from the newest checkpoint in out_dir; without --preset, every option not
        given is the saved run's (its config.json), except the per-call ones (out_dir, time_budget,
        devices, cpu_devices and the multi-process settings).
      devices: devices the meta-batch is split over (0: every device JAX sees, on every host).
      cpu_devices: host CPU devices to create (`--xla_force_host_platform_device_count`, set before
        JAX starts; unused where JAX finds a GPU). 0 (default): the largest divisor of
        meta_batch_size that is at most the CPU core count — measured on the 2-core CPU, 2 host
        devices run the default meta-iteration 3x faster than one (benchmarks/RESULTS.md §8).
      coordinator_address: host:port of process 0 for multi-host training (`jax.distributed`);
        empty for a single process.
      num_processes: number of processes in a multi-host run.
      process_id: this process's index in a multi-host run (process 0 writes config.json,
        metrics.jsonl and TensorBoard).
      impl: the envs' physics: "jax" (MJX), "warp" (MuJoCo Warp; needs `pip install
        'mjx_maml[warp]'`) or "auto" ("warp" on a GPU where warp-lang is installed, else "jax"; a
        --resume keeps the saved run's). config.json records the one used (envs/impls.py).
      mixed_step: how a batch of several families is stepped: "per-family" (one physics call per
        family, `envs.VectorEnv`), "union" (one per union scene of the families that share a friction
        cone and table, `envs.union.UnionVectorEnv`; a family steps as in its own scene, up to the
        solver's rounding) or "union-elliptic" (one per table, every family on Meta-World's elliptic
        cone; peg-insert-side's scripted expert drops to 80 % there) or "auto" ("union" under "warp"
        for a task set of several families, else "per-family"; a --resume keeps the saved run's).
        The unions are for the GPU under "warp", where ML10's ten family steps per env step are
        launch-bound (benchmarks/RESULTS.md §7); config.json records the one used.
      maml: MAML-PPO's hyper-parameters.
    """

    task_set: str = "ML1:reach-v3"
    algorithm: str = "maml"
    imports: tuple[str, ...] = ()
    seed: int = 0
    iterations: int = 80
    checkpoint_every: int = 10
    time_budget: float = 0.0
    out_dir: Path = Path("runs/maml")
    resume: bool = False
    devices: int = 0
    cpu_devices: int = 0
    coordinator_address: str = ""
    num_processes: int = 1
    process_id: int = 0
    impl: Literal[cli.IMPL_CHOICES] = "auto"
    mixed_step: Literal[cli.MIXED_STEP_CHOICES] = "auto"
    maml: MAMLConfig = MAMLConfig(meta_batch_size=10, episodes_per_task=4, horizon=150, hidden_sizes=(100, 100))

    def __post_init__(self):
        check_finite_fields(self)
        for name in ("iterations", "checkpoint_every", "num_processes"):
            value = getattr(self, name)
            if not isinstance(value, int) or value <= 0:
                raise ValueError(f"{name} must be a positive integer; got {value!r}")
        if self.time_budget < 0:
            raise ValueError(f"time_budget must be >= 0 seconds (0: none); got {self.time_budget}")
        if self.time_budget and self.num_processes > 1:  # each process would time itself: they could stop apart
            raise ValueError(f"time_budget works in single-process runs only; got {self.time_budget:g} s with "
                             f"num_processes {self.num_processes}")
        if self.cpu_devices < 0:
            raise ValueError(f"cpu_devices must be >= 0 (0: one per core that divides meta_batch_size); got {self.cpu_devices}")
        if self.devices < 0:
            raise ValueError(f"devices must be >= 0 (0: all devices); got {self.devices}")
        if not 0 <= self.process_id < self.num_processes:
            raise ValueError(f"process_id must be in [0, num_processes={self.num_processes}); got {self.process_id}")
        if self.impl not in cli.IMPL_CHOICES:
            raise ValueError(f"impl must be one of {', '.join(map(repr, cli.IMPL_CHOICES))}; got {self.impl!r}")
        if self.mixed_step not in cli.MIXED_STEP_CHOICES:
            raise ValueError(f"mixed_step must be one of {', '.join(map(repr, cli.MIXED_STEP_CHOICES))}; got {self.mixed_step!r}")
        if self.num_processes > 1 and not self.coordinator_address:
            raise ValueError("a multi-process run (num_processes > 1) needs --coordinator-address host:port")

    @property
    def algorithm_config(self) -> Any:
        """The settings of the chosen algorithm (e.g. `maml`); imports the algorithm registry, so the
        modules in `imports` must be imported first (`load_algorithm`).

        Raises:
          ValueError: for an unregistered algorithm, or one whose settings field TrainConfig lacks.
        """
        from mjx_maml.learner import settings_field

        name = settings_field(self.algorithm)
        settings = getattr(self, name, None)
        if not dataclasses.is_dataclass(settings):
            fields = [f.name for f in dataclasses.fields(self) if dataclasses.is_dataclass(getattr(self, f.name))]
            raise ValueError(f"algorithm {self.algorithm!r} has no settings in TrainConfig (no field {name!r}); "
                             f"settings fields: {', '.join(fields)}")
        return settings


def config_json(config: TrainConfig) -> dict[str, Any]:
    return json.loads(json.dumps(dataclasses.asdict(config), default=str))


# The choices a config may leave "auto" and a resume takes from the saved run, with the value of runs
# saved before the option existed (MJX's JAX physics, family by family).
AUTO_FROM_SAVED: dict[str, str] = {"impl": "jax", "mixed_step": "per-family"}


def with_saved_choices(config: TrainConfig, saved: dict[str, Any]) -> TrainConfig:
    """`config` with each "auto" of `AUTO_FROM_SAVED` replaced by the saved run's choice (a resume runs
    on the saved run's physics and mixed step)."""
    return dataclasses.replace(config, **{key: saved.get(key, old) for key, old in AUTO_FROM_SAVED.items()
                                          if getattr(config, key) == "auto"})


def check_resumable(saved: dict[str, Any], config: TrainConfig) -> None:
    """Raises ValueError naming every numbers-changing field (dotted, e.g. `maml.outer_lr`) whose value
    differs from the saved run's."""
    absent = object()
    now = cli.flatten(config_json(with_saved_choices(config, saved)))
    before = {**AUTO_FROM_SAVED, **cli.flatten(saved)}

    def show(value: Any) -> str:
        return "(absent)" if value is absent else repr(value)

    keys = [*now, *(k for k in before if k not in now)]
    diffs = [f"{k}: saved {show(before.get(k, absent))}, now {show(now.get(k, absent))}" for k in keys
             if k.split(".")[0] not in RESUMABLE_FIELDS and before.get(k, absent) != now.get(k, absent)]
    if diffs:
        raise ValueError("--resume with a config that differs from the saved run's: " + "; ".join(diffs))


def truncate_metrics(path: Path, iteration: int) -> None:
    """Keeps the lines of iterations <= `iteration` (atomically, via a temp file and rename)."""
    lines = path.read_text().splitlines(keepends=True) if path.exists() else []
    kept = [line for line in lines if line.strip() and json.loads(line)["iteration"] <= iteration]
    if len(kept) != iteration:
        raise ValueError(f"--resume: {path} has {len(kept)} lines up to iteration {iteration}; expected {iteration}")
    atomic_write_text(path, "".join(kept))


def to_record(metrics: dict[str, Any], families: tuple[str, ...]) -> dict[str, float]:
    """Flattens per-family vectors into `<key>/<family>` scalars."""
    record = {}
    for key, value in metrics.items():
        if value.ndim == 0:
            record[key] = float(value)
        else:
            record.update({f"{key}/{family}": float(v) for family, v in zip(families, value)})
    return record


def progress_fields(record: dict[str, float]) -> dict[str, str]:
    """The progress line's fields: pre -> post success and return, their gap (whether adaptation helps),
    the inner step's KL (whether it moves the policy) and the throughput."""
    return {
        "S": f"{record['pre_success']:.2f}->{record['post_success']:.2f}",
        "gap_S": f"{record['gap_success']:+.2f}",
        "R": f"{record['pre_return']:.0f}->{record['post_return']:.0f}",
        "inner_kl": f"{record['inner_kl']:.1e}",
        "sps": f"{record['time/env_steps_per_s']:.0f}",
    }


MAX_PROBLEMS = 4  # non-finite quantities named in a NonFiniteError


class NonFiniteError(RuntimeError):
    """A NaN or infinity in an iteration's metrics or train state; the run stopped before saving it."""


def finite_flags(tree: Any) -> Any:
    """(L,) bools: whether each floating-point leaf of `tree` is finite everywhere (jit it)."""
    import jax
    import jax.numpy as jnp

    return jnp.stack([jnp.isfinite(x).all() for x in jax.tree.leaves(tree) if jnp.issubdtype(x.dtype, jnp.inexact)])


def float_leaf_names(tree: Any) -> list[str]:
    """Dotted paths of the floating-point leaves of `tree`, in `finite_flags` order."""
    import jax
    import jax.numpy as jnp

    return [jax.tree_util.keystr(path, simple=True, separator=".")
            for path, x in jax.tree_util.tree_flatten_with_path(tree)[0] if jnp.issubdtype(x.dtype, jnp.inexact)]


def non_finite_leaves(tree: Any, flags: Any) -> list[str]:
    """'<path> has n non-finite values (nan, inf)' for each floating-point leaf whose flag is False."""
    import jax
    import numpy as np

    leaves = [x for x in jax.tree.leaves(tree) if np.issubdtype(x.dtype, np.inexact)]
    problems = []
    for name, leaf, ok in zip(float_leaf_names(tree), leaves, np.asarray(flags)):
        if not ok:
            values = np.asarray(jax.device_get(leaf))
            kinds = [kind for kind, mask in (("nan", np.isnan(values)), ("inf", np.isinf(values))) if mask.any()]
            problems.append(f"{name} has {int((~np.isfinite(values)).sum())} non-finite values ({', '.join(kinds)})")
    return problems


def check_run_dir(config: TrainConfig) -> int | None:
    """The checks of --out-dir and --resume that need nothing heavy; run before anything is computed.

    Returns:
      the newest checkpoint's iteration if a resume has nothing left to do (--iterations at most
      it; no file is touched then), else None (the output dir then exists and is writable).

    Raises:
      ValueError: a resume without a run or with a config that changes the numbers, a fresh run into
        a directory that holds one, or an output dir that cannot be created or written.
    """
    out = config.out_dir
    config_path = out / "config.json"
    if config.resume:
        if not config_path.exists():
            raise ValueError(f"--resume: no run in {out} ({config_path} is missing)")
        check_resumable(runs.read_config(out), config)
        steps = finalised_steps(out / "checkpoints")
        if steps and steps[0] >= config.iterations:
            return steps[0]
    elif (out / "metrics.jsonl").exists() or (out / "checkpoints").exists():
        raise ValueError(f"{out} already holds a run; pass --resume to continue it or choose another --out-dir")
    prepare_output_dir(out)
    return None


def saved_imports(config: TrainConfig) -> tuple[str, ...]:
    """The --imports a resumed run was started with (its config.json), so a resume needs not repeat them."""
    if not config.resume:
        return ()
    return tuple(json.loads((config.out_dir / "config.json").read_text()).get("imports", ()))


def load_algorithm(config: TrainConfig) -> tuple[Any, Any]:
    """(the registered algorithm, its settings): imports the envs (quietly), the --imports modules and
    the algorithm registry. Starts no JAX backend."""
    cli.import_envs()
    import_modules(config.imports + saved_imports(config))
    from mjx_maml.learner import get_algorithm

    return get_algorithm(config.algorithm), config.algorithm_config


def train(config: TrainConfig) -> Path:
    """Runs (or resumes) meta-training; returns the path of metrics.jsonl.

    Raises:
      ValueError: unknown task set, a config the env cannot run, an output dir that cannot be written
        or already holds a run (without --resume), a mismatching config or no readable checkpoint on
        --resume.
      NonFiniteError: a NaN or infinity in an iteration's metrics or train state.
    """
    out = config.out_dir
    metrics_path, config_path = out / "metrics.jsonl", out / "config.json"
    done = check_run_dir(config)
    if done is not None:
        print(f"nothing to do: the run in {out} has {done} iterations (checkpoint {done}) and --iterations "
              f"{config.iterations} asks for no more; pass --iterations N > {done} to continue it", flush=True)
        return metrics_path

    started = time.perf_counter()
    algorithm, settings = load_algorithm(config)
    import envs.runtime
    import envs.task_sets
    import jax
    from tensorboardX import SummaryWriter
    from tqdm import tqdm

    from mjx_maml.checkpoint import Checkpointer
    from mjx_maml.sharding import device_mesh

    if config.num_processes > 1:
        jax.distributed.initialize(config.coordinator_address, config.num_processes, config.process_id)
    mesh = device_mesh(config.devices or None)
    n_devices = mesh.devices.size
    if config.resume:
        config = with_saved_choices(config, runs.read_config(config.out_dir))
    task_set = envs.task_sets.get(config.task_set, config.seed, impl=config.impl, mixed_step=config.mixed_step)
    config = dataclasses.replace(config, impl=envs.task_sets.impl_of(task_set),  # "auto" resolved, for config.json
                                 mixed_step=envs.task_sets.mixed_step_of(task_set))
    families = tuple(task_set.train_families)
    envs_per_family = settings.envs_per_family(n_devices)
    # every family's envs on each device (PAPER's ten families: ten times meta_batch_size x episodes)
    if mesh.devices.flat[0].platform == "cpu" and envs.runtime.lapack_may_deadlock(n_devices, len(families) * envs_per_family):
        envs.runtime.use_xla_linalg_on_cpu()  # before anything (the env's settle included) lowers a Cholesky
    env = task_set.make_env(families, envs_per_family)
    learner = algorithm.make_learner(settings, env, task_set, mesh)
    train_state = learner.init(jax.random.PRNGKey(config.seed))
    is_writer = config.process_id == 0

    checkpointer = Checkpointer(out / "checkpoints")
    if config.resume:
        train_state, unreadable = checkpointer.restore_newest_readable(learner.state_template())
        for err in unreadable:
            moved = f"; moved it to {checkpointer.set_aside(err.step)}" if is_writer else ""
            cli.status(PROG, f"warning: {err}{moved}")
        if is_writer:
            truncate_metrics(metrics_path, int(train_state.iteration))
        cli.status(PROG, f"resumed from checkpoint {int(train_state.iteration)} "
                         f"(iteration {int(train_state.iteration)} of {config.iterations})")
    elif is_writer:
        atomic_write_text(config_path, json.dumps(config_json(config), indent=2))
    start = int(train_state.iteration)

    t0 = time.perf_counter()
    meta_iteration = learner.meta_iteration.lower(train_state, train_state.rng).compile()
    all_finite = jax.jit(finite_flags)
    compile_s = time.perf_counter() - t0
    writer = SummaryWriter(str(out / "tb"), purge_step=start) if is_writer else None
    bar = tqdm(total=config.iterations, initial=start, desc=f"{config.algorithm} {config.task_set}", dynamic_ncols=True)
    bar.write(
        f"compiled the meta-iteration in {compile_s:.1f} s; {learner.env_steps_per_iteration} env steps "
        f"per iteration over {n_devices} device(s)"
    )
    record: dict[str, Any] = {}
    stopped_at = None  # the iteration where --time-budget stopped this call
    try:
        with metrics_path.open("a") if is_writer else contextlib.nullcontext() as metrics_file:
            for _ in range(start, config.iterations):
                t0 = time.perf_counter()
                if record and config.time_budget and t0 - started + record["time/iteration_s"] > config.time_budget:
                    stopped_at = record["iteration"]
                    if checkpointer.latest_step() != stopped_at:
                        checkpointer.save(train_state)
                    break
                rng, key = jax.random.split(train_state.rng)
                new_state, metrics = meta_iteration(train_state.replace(rng=rng), key)
                metrics = jax.device_get(metrics)
                iteration_s = time.perf_counter() - t0
                iteration = int(new_state.iteration)
                record = {
                    "iteration": iteration,
                    "env_steps": iteration * learner.env_steps_per_iteration,
                    **to_record(metrics, families),
                    "time/iteration_s": iteration_s,
                    "time/env_steps_per_s": learner.env_steps_per_iteration / iteration_s,
                }
                flags = all_finite(new_state)
                bad_metrics = non_finite_items(record)
                if bad_metrics or not bool(flags.all()):
                    problems = [f"{k} is {v}" for k, v in bad_metrics] + non_finite_leaves(new_state, flags)
                    if len(problems) > MAX_PROBLEMS:
                        problems[MAX_PROBLEMS:] = [f"and {len(problems) - MAX_PROBLEMS} more"]
                    newest = checkpointer.latest_step()
                    raise NonFiniteError(
                        f"iteration {iteration}: {'; '.join(problems)}; the run stopped before writing iteration "
                        f"{iteration} (metrics.jsonl ends at iteration {iteration - 1}; newest checkpoint: "
                        f"{'none' if newest is None else newest})"
                    )
                train_state = new_state
                if is_writer:
                    metrics_file.write(json.dumps(record, allow_nan=False) + "\n")
                    metrics_file.flush()
                    for key_, value in record.items():
                        if key_ != "iteration":
                            writer.add_scalar(key_, value, iteration)
                if iteration % config.checkpoint_every == 0 or iteration == config.iterations:
                    checkpointer.save(train_state)
                bar.set_postfix(progress_fields(record))
                bar.update()
    finally:
        bar.close()
        if writer is not None:
            writer.close()
        checkpointer.close()
    if is_writer:
        print(summary_line(config, start, record, stopped_at), flush=True)
    return metrics_path


def summary_line(config: TrainConfig, start: int, record: dict[str, Any], stopped_at: int | None = None) -> str:
    """`done: ...` with the iterations run, the last iteration's success and return and the outputs, or
    `stopped at the time budget: ...` with the same and how to continue."""
    finals = "".join(f", post_{key} {record[f'post_{key}']:.2f} (pre {record[f'pre_{key}']:.2f})"
                     for key in ("success", "return") if f"post_{key}" in record)
    outputs = f"outputs in {config.out_dir} (config.json, metrics.jsonl, tb/, checkpoints/)"
    if stopped_at is not None:
        return (f"stopped at the time budget ({config.time_budget:g} s): {stopped_at} of {config.iterations} iterations "
                f"({stopped_at - start} in this call) of {config.algorithm} on {config.task_set}{finals}; checkpoint "
                f"{stopped_at} saved; continue with --resume; {outputs}")
    return (f"done: {config.iterations} iterations ({config.iterations - start} in this call) of {config.algorithm} "
            f"on {config.task_set}{finals}; {outputs}")


def default_cpu_devices(meta_batch_size: int) -> int:
    """The most host devices (at most one per core) over which the meta-batch splits evenly."""
    cores = os.cpu_count() or 1
    return max(d for d in range(1, cores + 1) if meta_batch_size % d == 0)


def split_preset(argv: list[str]) -> tuple[str, list[str]]:
    """(`--preset NAME` or `--preset=NAME`, the other arguments); "default" if not given.

    Raises:
      ValueError: for an unknown preset or a missing name.
    """
    name, rest, args = "default", [], list(argv)
    while args:
        arg = args.pop(0)
        if arg == "--preset":
            if not args:
                raise ValueError(f"--preset needs a name; allowed: {', '.join(PRESETS)}")
            name = args.pop(0)
        elif arg.startswith("--preset="):
            name = arg.split("=", 1)[1]
        else:
            rest.append(arg)
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; allowed: " + "; ".join(f"{k} ({v[0]})" for k, v in PRESETS.items()))
    return name, rest


def preset_config(name: str) -> TrainConfig:
    """The TrainConfig whose algorithm settings are preset `name` (the run's sizes stay the defaults)."""
    base = TrainConfig()
    return dataclasses.replace(base, maml=dataclasses.replace(base.maml, **PRESETS[name][1]))


# What a --resume takes from the command line alone, never from the saved run: where and on what this
# call runs, and its own time budget. Every other option a resume is not given is the saved run's.
PER_CALL_FIELDS = ("out_dir", "resume", "time_budget", "devices", "cpu_devices", "coordinator_address",
                   "num_processes", "process_id")


def parse_args(argv: list[str]) -> TrainConfig:
    """The TrainConfig of a command line: `--preset NAME` (anywhere) picks the algorithm settings,
    every other option overrides single fields of it. With --resume and no --preset, every option not
    given is the saved run's (its config.json) but those of `PER_CALL_FIELDS`, so `--out-dir DIR
    --resume [--iterations N]` continues a run as it was started; with a --preset, the command line
    is taken as given (check_resumable then names what differs from the saved run).

    Raises:
      ValueError: an unknown preset, an invalid value or an unreadable saved config; SystemExit: for
        --help and unknown options.
    """
    preset, rest = split_preset(argv)
    default = preset_config(preset)
    saved = Path(cli.option_value(rest, "--out-dir") or default.out_dir) / "config.json"  # none: check_run_dir names it
    if "--resume" in rest and len(rest) == len(argv) and saved.is_file():  # a resume that names no preset
        default = cli.with_saved_options(default, saved, PER_CALL_FIELDS, upgrade=runs.upgraded)
    return tyro.cli(TrainConfig, args=rest, default=default, prog="python -m mjx_maml.train",
                    description=DESCRIPTION, config=(tyro.conf.OmitArgPrefixes,))


def main(argv: list[str] | None = None) -> None:
    """The command line: parses `argv` (default sys.argv), checks the run dir, then trains."""
    try:
        config = parse_args(sys.argv[1:] if argv is None else argv)
        if check_run_dir(config) is None:  # fails fast; nothing to import for a resume with nothing to do
            _, settings = load_algorithm(config)
            import envs.runtime

            cpu_devices = config.cpu_devices or default_cpu_devices(settings.meta_batch_size)
            envs.runtime.configure(cpu_devices=cpu_devices)
        train(config)
    except ValueError as err:
        cli.exit_with_error(PROG, err, 2)
    except NonFiniteError as err:
        cli.exit_with_error(PROG, err, 1)


if __name__ == "__main__":
    main()
