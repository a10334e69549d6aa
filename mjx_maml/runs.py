"""Loading a training run for evaluation: its saved config, its algorithm's learner, its newest state.

A run directory (written by `python -m mjx_maml.train`) holds `config.json` (the TrainConfig as JSON),
`metrics.jsonl` and `checkpoints/`. `load_run` rebuilds the run's learner exactly as training built
it (its algorithm, config and task set, on one device) and restores the newest checkpoint (or a chosen
one) into the learner's state template. An unreadable newest checkpoint is refused, naming it and the
newest readable one (an evaluation states which checkpoint it measured; it never falls back silently).

`read_config` is plain Python (checks before JAX starts); `load_run` imports the heavy modules.
A config.json saved before a setting existed is read with the value that run had (`upgraded`).
"""

from __future__ import annotations

import copy
import dataclasses
import json
from pathlib import Path
from typing import Any, Callable

from mjx_maml.extensions import import_modules


@dataclasses.dataclass(frozen=True)
class Run:
    """A trained run.

    Attributes:
      dir: the run directory.
      task_set_name: its `--task-set`; seed: its `--seed`; algorithm: its `--algorithm`.
      config: the algorithm's config (e.g. a MAMLConfig) as trained.
      task_set: the resolved task set (`envs.task_sets.get`), which also builds its batch envs.
      learner: the algorithm's learner over the run's train families (one device).
      state: the evaluated checkpoint's state (the newest, or `--checkpoint N`); iteration: its
        meta-iteration.
    """

    dir: Path
    task_set_name: str
    seed: int
    algorithm: str
    config: Any
    task_set: Any
    learner: Any  # a mjx_maml.learner.MetaLearner
    state: Any
    iteration: int

    @property
    def metrics_path(self) -> Path:
        return self.dir / "metrics.jsonl"


# Settings added to an algorithm's config after runs were saved: (settings key, field) -> the value a
# run saved before the field existed ran with, from its saved settings, so that a resume continues and
# an evaluation adapts such a run as it was trained.
ADDED_SETTINGS: dict[tuple[str, str], Callable[[dict], Any]] = {
    ("maml", "inner_clip"): lambda maml: maml["clip"],  # the inner surrogate was clipped at `clip`
    ("maml", "inner_max_kl"): lambda maml: 0.0,  # the inner step was not capped
}


def upgraded(saved: dict) -> dict:
    """A copy of `saved` (a config.json's dict) with each of `ADDED_SETTINGS` it lacks filled in (those
    whose source setting is missing too are left to the config's default)."""
    saved = copy.deepcopy(saved)
    for (key, field), before in ADDED_SETTINGS.items():
        settings = saved.get(key)
        if isinstance(settings, dict) and field not in settings:
            try:
                settings[field] = before(settings)
            except KeyError:
                pass
    return saved


def config_from_json(config_type: type, saved: dict) -> Any:
    """An algorithm config dataclass from its JSON dict (lists back to tuples)."""
    return config_type(**{k: tuple(v) if isinstance(v, list) else v for k, v in saved.items()})


def read_config(run_dir: Path) -> dict:
    """The run's config.json (`upgraded`).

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
    return upgraded(saved)


def load_run(run_dir: Path, step: int = 0, impl: str = "jax", mixed_step: str = "per-family") -> Run:
    """Reads `run_dir`'s config.json, rebuilds its learner and restores checkpoint `step` (0: the newest).

    `impl`: the physics of the task set's envs ("jax", "warp" or "auto"; envs/impls.py), whichever the
    run was trained on (the policy does not depend on it); `mixed_step`: how its batch envs step several
    families, one of `envs.task_sets.MIXED_STEPS`, whichever the run was trained with.

    Raises:
      ValueError: naming the run dir, config file or checkpoint that is missing, unreadable or corrupt
        (for an unreadable newest checkpoint, also the newest readable one).
    """
    import envs.task_sets
    from mjx_maml.checkpoint import CheckpointError, Checkpointer
    from mjx_maml.learner import get_algorithm, settings_field

    run_dir = Path(run_dir)
    saved = read_config(run_dir)
    import_modules(saved.get("imports", []))
    algorithm_name = saved.get("algorithm", "maml")
    algorithm = get_algorithm(algorithm_name)
    settings_key = settings_field(algorithm_name)
    config_path = run_dir / "config.json"
    try:
        config = config_from_json(algorithm.config_type, saved[settings_key])
    except (KeyError, TypeError) as err:
        raise ValueError(f"{config_path} has no valid {settings_key!r} settings: {err!r}") from err
    checkpoints = run_dir / "checkpoints"
    if not checkpoints.is_dir():
        raise ValueError(f"run dir {run_dir} has no checkpoints ({checkpoints} is missing)")
    task_set = envs.task_sets.get(saved["task_set"], saved["seed"], impl=impl, mixed_step=mixed_step)
    families = tuple(task_set.train_families)
    learner = algorithm.make_learner(config, task_set.make_env(families, config.envs_per_family(1)), task_set)
    checkpointer = Checkpointer(checkpoints)
    context = f"evaluate {run_dir}"
    try:
        if step:
            if step not in checkpointer.steps():
                raise ValueError(
                    f"{context}: no checkpoint {step} in {checkpoints} (finalised: {checkpointer.steps() or 'none'})"
                )
            state = checkpointer.restore(step, learner.state_template(), context)
        else:
            try:
                state = checkpointer.restore_latest(learner.state_template(), context)
            except CheckpointError as err:
                raise CheckpointError(f"{err}{readable_hint(checkpointer, learner, context)}", err.step) from err.__cause__
    finally:
        checkpointer.close()
    return Run(run_dir, saved["task_set"], saved["seed"], algorithm_name, config, task_set, learner, state, int(state.iteration))


def readable_hint(checkpointer: Any, learner: Any, context: str) -> str:
    """'; checkpoint N is readable (--checkpoint N evaluates it)' for the newest readable older one, or ''."""
    from mjx_maml.checkpoint import CheckpointError

    try:
        state, _ = checkpointer.restore_newest_readable(learner.state_template(), context)
    except CheckpointError:
        return "; no older checkpoint is readable either"
    return f"; checkpoint {int(state.iteration)} is readable (--checkpoint {int(state.iteration)} evaluates it)"
