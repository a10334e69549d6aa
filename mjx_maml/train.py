"""`python -m mjx_maml.train`: meta-train a meta-RL algorithm (MAML-PPO) on a Meta-World task set.

Writes, under --out-dir: `config.json`, `metrics.jsonl` (one JSON line per meta-iteration),
TensorBoard events in `tb/`, and orbax checkpoints in `checkpoints/` every --checkpoint-every
iterations and at the end. `--resume` restores the newest checkpoint, truncates metrics.jsonl to
its iteration and continues; with the same config the metrics match an uninterrupted run exactly
(keys under `time/` are host wall-clock measurements and naturally differ).
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import envs.runtime
import envs.task_sets
import jax
import numpy as np
import tyro
from tensorboardX import SummaryWriter
from tqdm import tqdm

from mjx_maml.agents.maml_config import PRESETS, MAMLConfig
from mjx_maml.checkpoint import Checkpointer
from mjx_maml.extensions import import_modules
from mjx_maml.learner import get_algorithm
from mjx_maml.sharding import device_mesh

# Settings that do not change the numbers of a run; every other field must match on --resume.
# The device layout does not change the numbers either: the meta-batch splits the same way over any
# device count (see mjx_maml.agents.maml).
RESUMABLE_FIELDS = (
    "iterations", "checkpoint_every", "out_dir", "resume",
    "devices", "cpu_devices", "coordinator_address", "num_processes", "process_id",
)


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Meta-training run.

    Attributes:
      task_set: benchmark name ("ML1:reach-v3", "ML1:push-v3", "ML10", ...).
      algorithm: the registered algorithm to train (`mjx_maml.learner`); its settings are the field
        of the same name ("maml": --meta-batch-size, --inner-lr, ...).
      imports: modules to import first, comma separated, which register extra task families, task
        sets or algorithms (e.g. examples.battery_removal); recorded in config.json.
      seed: seeds the policy init, task sampling, rollouts and the task set's variants.
      iterations: total meta-iterations (a resumed run continues up to this count).
      checkpoint_every: save a checkpoint every this many iterations (and after the last).
      out_dir: run directory.
      resume: continue from the newest checkpoint in out_dir.
      devices: devices the meta-batch is split over (0: every device JAX sees, on every host).
      cpu_devices: host CPU devices to create (`--xla_force_host_platform_device_count`, set before
        JAX starts; unused where JAX finds a GPU). 0 (default): the largest divisor of
        meta_batch_size that is at most the CPU core count — measured on the 2-core CPU, 2 host
        devices run the default meta-iteration 3x faster than one (benchmarks/RESULTS.md §8).
      coordinator_address: host:port of process 0 for multi-host training (`jax.distributed`);
        empty for a single process.
      num_processes: number of processes in a multi-host run.
      process_id: this process's index in a multi-host run (process 0 writes metrics and TensorBoard).
      maml: MAML-PPO's hyper-parameters.
    """

    task_set: str = "ML1:reach-v3"
    algorithm: str = "maml"
    imports: tuple[str, ...] = ()
    seed: int = 0
    iterations: int = 80
    checkpoint_every: int = 10
    out_dir: Path = Path("runs/maml")
    resume: bool = False
    devices: int = 0
    cpu_devices: int = 0
    coordinator_address: str = ""
    num_processes: int = 1
    process_id: int = 0
    maml: MAMLConfig = MAMLConfig(meta_batch_size=10, episodes_per_task=4, horizon=150, hidden_sizes=(100, 100))

    def __post_init__(self):
        for name in ("iterations", "checkpoint_every", "num_processes"):
            value = getattr(self, name)
            if not isinstance(value, int) or value <= 0:
                raise ValueError(f"{name} must be a positive integer; got {value!r}")
        if self.cpu_devices < 0:
            raise ValueError(f"cpu_devices must be >= 0 (0: one per core that divides meta_batch_size); got {self.cpu_devices}")
        if self.devices < 0:
            raise ValueError(f"devices must be >= 0 (0: all devices); got {self.devices}")
        if not 0 <= self.process_id < self.num_processes:
            raise ValueError(f"process_id must be in [0, num_processes={self.num_processes}); got {self.process_id}")
        if self.num_processes > 1 and not self.coordinator_address:
            raise ValueError("a multi-process run (num_processes > 1) needs --coordinator-address host:port")
        if not dataclasses.is_dataclass(getattr(self, self.algorithm, None)):
            raise ValueError(f"algorithm {self.algorithm!r} has no settings in TrainConfig; allowed: maml")

    @property
    def algorithm_config(self) -> Any:
        """The settings of the chosen algorithm (e.g. `maml`)."""
        return getattr(self, self.algorithm)


TRAIN_HELP = "Meta-train a meta-RL algorithm on a task set. --preset NAME first picks the algorithm settings: " + "; ".join(
    f"{k}: {v[0]}" for k, v in PRESETS.items()
) + " (options given after it override single settings)."


def config_json(config: TrainConfig) -> dict[str, Any]:
    return json.loads(json.dumps(dataclasses.asdict(config), default=str))


def check_resumable(saved: dict[str, Any], config: TrainConfig) -> None:
    """Raises ValueError naming every numbers-changing field that differs from the saved run."""
    current = config_json(config)
    diffs = [f"{k}: saved {saved.get(k)!r}, now {v!r}" for k, v in current.items() if k not in RESUMABLE_FIELDS and saved.get(k) != v]
    if diffs:
        raise ValueError("--resume with a config that differs from the saved run's: " + "; ".join(diffs))


def truncate_metrics(path: Path, iteration: int) -> None:
    """Keeps the lines of iterations <= `iteration` (atomically, via a temp file and rename)."""
    lines = path.read_text().splitlines(keepends=True) if path.exists() else []
    kept = [line for line in lines if line.strip() and json.loads(line)["iteration"] <= iteration]
    if len(kept) != iteration:
        raise ValueError(f"--resume: {path} has {len(kept)} lines up to iteration {iteration}; expected {iteration}")
    tmp = path.with_suffix(".jsonl.tmp")
    tmp.write_text("".join(kept))
    os.replace(tmp, path)


def to_record(metrics: dict[str, np.ndarray], families: tuple[str, ...]) -> dict[str, float]:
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


def train(config: TrainConfig) -> Path:
    """Runs (or resumes) meta-training; returns the path of metrics.jsonl.

    Raises:
      ValueError: unknown task set, a config the env cannot run, an output dir that already holds a
        run (without --resume), or a missing / corrupt / mismatching checkpoint on --resume.
    """
    out = config.out_dir
    metrics_path, config_path = out / "metrics.jsonl", out / "config.json"
    if config.resume:
        if not config_path.exists():
            raise ValueError(f"--resume: no run in {out} ({config_path} is missing)")
        check_resumable(json.loads(config_path.read_text()), config)
    elif metrics_path.exists() or (out / "checkpoints").exists():
        raise ValueError(f"{out} already holds a run; pass --resume to continue it or choose another --out-dir")

    import_modules(config.imports)
    algorithm = get_algorithm(config.algorithm)
    if config.num_processes > 1:
        jax.distributed.initialize(config.coordinator_address, config.num_processes, config.process_id)
    mesh = device_mesh(config.devices or None)
    n_devices = mesh.devices.size
    settings = config.algorithm_config
    if settings.meta_batch_size % n_devices:
        raise ValueError(
            f"meta_batch_size {settings.meta_batch_size} does not divide over {n_devices} devices; "
            f"use a multiple of {n_devices} or set --devices"
        )
    task_set = envs.task_sets.get(config.task_set, config.seed)
    families = tuple(task_set.train_families)
    env = task_set.make_env(families, settings.envs_per_family(n_devices))
    learner = algorithm.make_learner(settings, env, task_set, mesh)
    train_state = learner.init(jax.random.PRNGKey(config.seed))

    out.mkdir(parents=True, exist_ok=True)
    checkpointer = Checkpointer(out / "checkpoints")
    if config.resume:
        train_state = checkpointer.restore_latest(learner.state_template())
        truncate_metrics(metrics_path, int(train_state.iteration))
    else:
        config_path.write_text(json.dumps(config_json(config), indent=2))
    start = int(train_state.iteration)

    t0 = time.perf_counter()
    meta_iteration = learner.meta_iteration.lower(train_state, train_state.rng).compile()
    compile_s = time.perf_counter() - t0
    writer = SummaryWriter(str(out / "tb"), purge_step=start)
    bar = tqdm(total=config.iterations, initial=start, desc=f"{config.algorithm} {config.task_set}", dynamic_ncols=True)
    bar.write(
        f"compiled the meta-iteration in {compile_s:.1f} s; {learner.env_steps_per_iteration} env steps "
        f"per iteration over {n_devices} device(s)"
    )
    is_writer = config.process_id == 0
    with metrics_path.open("a") as metrics_file:
        for _ in range(start, config.iterations):
            t0 = time.perf_counter()
            rng, key = jax.random.split(train_state.rng)
            train_state, metrics = meta_iteration(train_state.replace(rng=rng), key)
            metrics = jax.device_get(metrics)
            iteration_s = time.perf_counter() - t0
            iteration = int(train_state.iteration)
            record = {
                "iteration": iteration,
                "env_steps": iteration * learner.env_steps_per_iteration,
                **to_record(metrics, families),
                "time/iteration_s": iteration_s,
                "time/env_steps_per_s": learner.env_steps_per_iteration / iteration_s,
            }
            if is_writer:
                metrics_file.write(json.dumps(record) + "\n")
                metrics_file.flush()
                for key_, value in record.items():
                    if key_ != "iteration":
                        writer.add_scalar(key_, value, iteration)
            if iteration % config.checkpoint_every == 0 or iteration == config.iterations:
                checkpointer.save(train_state)
            bar.set_postfix(progress_fields(record))
            bar.update()
    bar.close()
    writer.close()
    checkpointer.close()
    return metrics_path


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


def main(argv: list[str] | None = None) -> None:
    try:
        preset, argv = split_preset(sys.argv[1:] if argv is None else argv)
        config = tyro.cli(TrainConfig, args=argv, default=preset_config(preset), prog="python -m mjx_maml.train",
                          config=(tyro.conf.OmitArgPrefixes,), description=TRAIN_HELP)
        envs.runtime.configure(cpu_devices=config.cpu_devices or default_cpu_devices(config.algorithm_config.meta_batch_size))
        train(config)
    except ValueError as err:
        print(f"mjx_maml.train: error: {err}", file=sys.stderr)
        raise SystemExit(2) from err


if __name__ == "__main__":
    main()
