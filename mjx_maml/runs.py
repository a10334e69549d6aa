"""Loading a training run for evaluation: its saved config, its algorithm's learner, its newest state.

A run directory (written by `python -m mjx_maml.train`) holds `config.json` (the TrainConfig as JSON),
`metrics.jsonl` and `checkpoints/`. `load_run` rebuilds the run's learner exactly as training built
it (its algorithm, config and task set, on one device) and restores the newest checkpoint into the
learner's state template.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import envs.task_sets
from mjx_maml.checkpoint import Checkpointer
from mjx_maml.extensions import import_modules
from mjx_maml.learner import MetaLearner, get_algorithm


@dataclasses.dataclass(frozen=True)
class Run:
    """A trained run.

    Attributes:
      dir: the run directory.
      task_set_name: its `--task-set`; seed: its `--seed`; algorithm: its `--algorithm`.
      config: the algorithm's config (e.g. a MAMLConfig) as trained.
      task_set: the resolved task set (`envs.task_sets.get`), which also builds its batch envs.
      learner: the algorithm's learner over the run's train families (one device).
      state: the newest checkpoint's state; iteration: its meta-iteration.
    """

    dir: Path
    task_set_name: str
    seed: int
    algorithm: str
    config: Any
    task_set: Any
    learner: MetaLearner
    state: Any
    iteration: int

    @property
    def metrics_path(self) -> Path:
        return self.dir / "metrics.jsonl"


def config_from_json(config_type: type, saved: dict) -> Any:
    """An algorithm config dataclass from its JSON dict (lists back to tuples)."""
    return config_type(**{k: tuple(v) if isinstance(v, list) else v for k, v in saved.items()})


def read_config(run_dir: Path) -> dict:
    """The run's config.json.

    Raises:
      ValueError: naming the run dir or config file that is missing or unreadable.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ValueError(f"run dir {run_dir} does not exist")
    config_path = run_dir / "config.json"
    try:
        saved = json.loads(config_path.read_text())
        saved["task_set"], saved["seed"]  # noqa: B018  (both must be present)
    except FileNotFoundError as err:
        raise ValueError(f"run dir {run_dir} holds no run: {config_path} is missing") from err
    except (json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(f"{config_path} is not a training run's config.json: {err!r}") from err
    return saved


def load_run(run_dir: Path) -> Run:
    """Reads `run_dir`'s config.json, rebuilds its learner and restores its newest checkpoint.

    Raises:
      ValueError: naming the run dir, config file or checkpoint that is missing, unreadable or corrupt.
    """
    run_dir = Path(run_dir)
    saved = read_config(run_dir)
    import_modules(saved.get("imports", []))
    algorithm_name = saved.get("algorithm", "maml")
    algorithm = get_algorithm(algorithm_name)
    config_path = run_dir / "config.json"
    try:
        config = config_from_json(algorithm.config_type, saved[algorithm_name])
    except (KeyError, TypeError) as err:
        raise ValueError(f"{config_path} has no valid {algorithm_name!r} settings: {err!r}") from err
    checkpoints = run_dir / "checkpoints"
    if not checkpoints.is_dir():
        raise ValueError(f"run dir {run_dir} has no checkpoints ({checkpoints} is missing)")
    task_set = envs.task_sets.get(saved["task_set"], saved["seed"])
    families = tuple(task_set.train_families)
    learner = algorithm.make_learner(config, task_set.make_env(families, config.envs_per_family(1)), task_set)
    checkpointer = Checkpointer(checkpoints)
    try:
        state = checkpointer.restore_latest(learner.state_template(), context=f"evaluate {run_dir}")
    finally:
        checkpointer.close()
    return Run(run_dir, saved["task_set"], saved["seed"], algorithm_name, config, task_set, learner, state, int(state.iteration))
