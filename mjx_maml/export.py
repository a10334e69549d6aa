"""`python -m mjx_maml.export`: a run's meta-policy as plain NumPy arrays, with its MJX score on the
goals it is to be scored on elsewhere.

    python -m mjx_maml.export --run-dir runs/push --out policy.npz          # 50 test goals per family
    /path/mw-venv/bin/python scripts/score_in_metaworld.py policy.npz       # the same goals in Meta-World

The .npz (`np.load(path)`) holds

- the network (`mjx_maml.policy.GaussianMLP`): `kernel_<i>` (in, out) and `bias_<i>` (out,) float32 of
  each Dense layer in order (tanh after every one but the last, whose output is the action mean),
  `log_std` (4,) (unused by a deterministic policy), and for a run with `--context-size N` (CAVIA)
  `context` (N,), appended to the (standardised) observation before the first layer;
- the observation standardisation (`mjx_maml.normalization`): `obs_mean`, `obs_var` (39,) and
  `obs_count` (); with count > 0 the network sees clip((obs - mean) / sqrt(var + variance_floor),
  -clip, clip), with `variance_floor` and `clip` stored beside them; with count 0, raw observations;
- the goals: `goal_family` (G,) str, `goal_rand_vec` (G, 6) float32 (Meta-World's `_last_rand_vec`,
  zero padded past the family's length), `goal_observable` (G,) bool;
- the MJX score of the mean action (no adaptation) on each goal over `horizon` steps:
  `mjx_success` (G,) 1.0 if any step succeeded, `mjx_return` (G,) undiscounted return,
  `mjx_first_success` (G,) int32 1-based step of the first success (0: none);
- with `--adapt-steps K` > 0, the same three after K fresh-data adaptation updates of each goal's
  params in MJX (`mjx_adapted_success`, `mjx_adapted_return`, `mjx_adapted_first_success`; the
  updates as `python -m mjx_maml.evaluate` takes them, their rollouts seeded by `--seed`);
- `adapt_fn`: the run's adaptation update of one task, serialised with `jax.export` for the CPU
  (uint8 bytes; `jax.export.deserialize`): `(network, obs (E, T, 39), action (E, T, 4), reward
  (E, T), success (E, T)) -> network`, where `network` is a dict of the arrays above (`kernel_<i>`,
  `bias_<i>`, `log_std`), obs and action those of E stochastic episodes of T = `adapt_horizon` steps
  played with that network (action the unclipped Gaussian sample; the env got it clipped to
  [-1, 1]), reward their rewards and success 1.0 at the steps whose `info["success"]` was set (the
  run's `success_bonus` reads it). It computes the advantages and takes the learner's update exactly
  as training and evaluation do, so another simulator can adapt the policy without this package (the
  scorer does);
- `meta`: a JSON string (format, activation, hidden sizes, the run, its task set, seed and
  iteration, the split, the horizon, the adaptation's episodes, horizon and steps, the JAX version
  that serialised `adapt_fn`).

`mjx_maml.export.numpy_policy(arrays)` is the reference NumPy forward pass (the scorer has its own
copy, since it runs where this package is not installed).
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path
from typing import Literal

import tyro

from mjx_maml import cli
from mjx_maml.outputs import prepare_output_dir
from mjx_maml.validation import check_finite_fields

PROG = "mjx_maml.export"
FORMAT = "mjx_maml.policy/2"
DESCRIPTION = __doc__.split("\n\n")[0]


@dataclasses.dataclass(frozen=True)
class ExportConfig:
    """Export of a trained run's meta-policy.

    Attributes:
      run_dir: the training run (its config.json and checkpoints/).
      out: the .npz to write (default: <run_dir>/policy.npz).
      checkpoint: the checkpoint (its iteration) to export; 0: the newest.
      split: whose goals to score: the task set's "test" (meta-test) or "train" variants.
      goals: goals per family, the first of the split's variants (Meta-World's order), 1 to 50.
      horizon: env steps of each scored episode (Meta-World's 500).
      adapt_steps: K, also score every goal after K fresh-data adaptation updates in MJX (0: only
        before adaptation). `adapt_fn` is exported either way.
      episodes: E, stochastic episodes per adaptation update (0: the run's episodes_per_task).
      adapt_horizon: T, env steps of those episodes (0: the run's horizon), at most 500.
      seed: seeds the MJX adaptation's rollouts.
      compile_cache: JAX's persistent compilation cache directory ("default": as the other commands).
    """

    run_dir: Path
    out: Path | None = None
    checkpoint: int = 0
    split: Literal["test", "train"] = "test"
    goals: int = 50
    horizon: int = 500
    adapt_steps: int = 0
    episodes: int = 0
    adapt_horizon: int = 0
    seed: int = 0
    compile_cache: str = "default"

    def __post_init__(self):
        check_finite_fields(self)
        if self.checkpoint < 0:
            raise ValueError(f"checkpoint must be >= 0 (0: the newest); got {self.checkpoint}")
        if not 1 <= self.goals <= 50:
            raise ValueError(f"goals must be in [1, 50] (Meta-World's variants per family); got {self.goals}")
        if not 1 <= self.horizon <= 500:
            raise ValueError(f"horizon must be in [1, 500] (Meta-World's episode length); got {self.horizon}")
        for name in ("adapt_steps", "episodes", "adapt_horizon"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0; got {getattr(self, name)}")
        if self.adapt_horizon > 500:
            raise ValueError(f"adapt_horizon must be at most 500 (Meta-World's episode length); got {self.adapt_horizon}")
        if self.out is not None and Path(self.out).suffix != ".npz":
            raise ValueError(f"out must name a .npz file; got {str(self.out)!r}")

    @property
    def out_path(self) -> Path:
        return Path(self.out) if self.out is not None else Path(self.run_dir) / "policy.npz"


def _array_name(path) -> str:
    """The export's name of one GaussianMLP param: `log_std`, `context`, or `kernel_<i>` / `bias_<i>` of Dense_<i>."""
    keys = [str(getattr(k, "key", k)) for k in path]
    if keys in (["params", "log_std"], ["params", "context"]):
        return keys[1]
    if len(keys) == 3 and keys[0] == "params" and keys[1].startswith("Dense_") and keys[2] in ("kernel", "bias"):
        return f"{keys[2]}_{int(keys[1].split('_')[1])}"
    raise ValueError(f"the policy's params hold {'/'.join(keys)}, which the export format does not name "
                     "(it holds a GaussianMLP: Dense_<i> kernel and bias, log_std, context)")


def named_params(params) -> dict:
    """The GaussianMLP's flax params as a flat dict `kernel_<i>`, `bias_<i>` (Dense layers in order),
    `log_std` and (CAVIA) `context`, leaves unchanged (works on traced arrays)."""
    import jax

    return {_array_name(path): leaf for path, leaf in jax.tree_util.tree_flatten_with_path(params)[0]}


def params_from_named(template, named: dict):
    """The inverse of `named_params`: `template`'s param tree with its leaves taken from `named`."""
    import jax

    return jax.tree_util.tree_map_with_path(lambda path, _: named[_array_name(path)], template)


def network_arrays(params) -> dict:
    """`named_params` as float32 NumPy arrays (what the .npz holds)."""
    import numpy as np

    return {name: np.asarray(leaf, np.float32) for name, leaf in named_params(params).items()}


def adaptation_function(adapter, episodes: int, horizon: int) -> bytes:
    """The adapter's update of one task from E = `episodes` x T = `horizon` samples, serialised for
    the CPU (`adapt_fn` in the module doc).

    Raises:
      ValueError: if the update keeps optimiser state between updates (e.g. Adam), which a function
        of the network alone cannot carry.
    """
    import jax
    import jax.numpy as jnp

    from mjx_maml.rollout import Trajectory

    if jax.tree.leaves(adapter.init_opt_state(adapter.params)):
        raise ValueError("the run's adaptation update keeps optimiser state between updates; "
                         "the export carries stateless updates only (SGD, Meta-SGD, the KL-sized step)")
    network = network_arrays(adapter.params)

    def update(named, obs, action, reward, success):
        params = params_from_named(adapter.params, named)
        traj = Trajectory(obs, action, adapter.policy.log_prob(params, obs, action), reward, success)
        new, _ = adapter.update(params, adapter.init_opt_state(params), traj, adapter.advantage_fn(obs, reward, success))
        return named_params(new)

    obs_size = network["kernel_0"].shape[0] - (network["context"].shape[0] if "context" in network else 0)
    action_size = network["log_std"].shape[0]
    specs = (
        {k: jax.ShapeDtypeStruct(v.shape, jnp.float32) for k, v in network.items()},
        jax.ShapeDtypeStruct((episodes, horizon, obs_size), jnp.float32),
        jax.ShapeDtypeStruct((episodes, horizon, action_size), jnp.float32),
        jax.ShapeDtypeStruct((episodes, horizon), jnp.float32),
        jax.ShapeDtypeStruct((episodes, horizon), jnp.float32),
    )
    return bytes(jax.export.export(jax.jit(update), platforms=["cpu"])(*specs).serialize())


def numpy_policy(arrays):
    """obs (..., 39) -> mean action (..., 4), in NumPy float64, from an export's arrays."""
    import numpy as np

    n_layers = sum(1 for k in arrays if str(k).startswith("kernel_"))
    var_floor, clip = float(arrays["variance_floor"]), float(arrays["clip"])

    def act(obs):
        x = np.asarray(obs, np.float64)
        if float(arrays["obs_count"]) > 0:
            x = np.clip((x - arrays["obs_mean"]) / np.sqrt(arrays["obs_var"].astype(np.float64) + var_floor), -clip, clip)
        if "context" in arrays:
            x = np.concatenate([x, np.broadcast_to(arrays["context"], x.shape[:-1] + arrays["context"].shape)], axis=-1)
        for i in range(n_layers):
            x = x @ arrays[f"kernel_{i}"].astype(np.float64) + arrays[f"bias_{i}"]
            x = np.tanh(x) if i < n_layers - 1 else x
        return x

    return act


def score_arrays(prefix: str, ret, success, length) -> dict:
    """`<prefix>_success`, `<prefix>_return` and `<prefix>_first_success` (0: none) of (G,) scores."""
    import numpy as np

    return {f"{prefix}_success": np.asarray(success, np.float32), f"{prefix}_return": np.asarray(ret, np.float32),
            f"{prefix}_first_success": np.where(np.asarray(success) > 0, length, 0).astype(np.int32)}


def export(config: ExportConfig, log=lambda message: None) -> dict:
    """Writes the export (see the module doc); returns its arrays.

    Raises:
      ValueError: a bad run dir or checkpoint, or an unwritable output (before any computation).
    """
    import jax
    import numpy as np

    from envs import layout
    from mjx_maml import normalization, runs
    from mjx_maml.adaptation import adapt, deterministic_summary
    from mjx_maml.evaluate import per_task, run_jitted
    from mjx_maml.outputs import atomic_path
    from mjx_maml.rollout import rollout

    runs.read_config(Path(config.run_dir))  # a missing or unreadable run dir first: --out defaults into it
    prepare_output_dir(config.out_path.parent, "--out's directory")
    t0 = time.perf_counter()
    run = runs.load_run(Path(config.run_dir), config.checkpoint)
    adapter = run.learner.adapter(run.state)
    families = getattr(run.task_set, f"{config.split}_families")  # the TaskSetLike protocol's
    split_tasks = getattr(run.task_set, f"{config.split}_tasks")
    pool = jax.tree.leaves(split_tasks)[0].shape[0] // len(families)
    if config.goals > pool:
        raise ValueError(f"goals must be at most {pool} (the variants per family of {run.task_set_name}'s "
                         f"{config.split} split); got {config.goals}")
    tasks = layout.pick_variants(split_tasks, len(families), np.tile(np.arange(config.goals), (len(families), 1)))
    env = run.task_set.make_env(families, config.goals)
    n = len(families) * config.goals
    episodes = config.episodes or run.config.episodes_per_task
    adapt_horizon = config.adapt_horizon or run.config.horizon
    log(f"scoring the meta-policy of iteration {run.iteration} on {config.goals} {config.split} goals of "
        f"{', '.join(families)} in MJX ({config.horizon} steps, mean actions)")

    def score(params, tasks):
        """(return, success, length, return to success) of every goal's mean-action episode, per-task params."""
        traj = rollout(env, adapter.policy.apply, params, tasks, jax.random.split(jax.random.PRNGKey(0), n),
                       config.horizon, deterministic=True)
        return deterministic_summary(traj)

    ret, success, length, _ = run_jitted("MJX score", score, (per_task(adapter.params, n), tasks), log)
    stats = adapter.policy.obs_stats or normalization.ObsStats.init(adapter.policy.observation_size)
    arrays = {
        **network_arrays(adapter.params),
        "obs_mean": np.asarray(stats.mean, np.float32), "obs_var": np.asarray(stats.var, np.float32),
        "obs_count": np.asarray(stats.count, np.float32),
        "variance_floor": np.float32(normalization.VARIANCE_FLOOR), "clip": np.float32(normalization.CLIP),
        "goal_family": np.repeat(np.asarray(families), config.goals),
        "goal_rand_vec": np.asarray(tasks.rand_vec, np.float32),
        "goal_observable": np.asarray(tasks.goal_observable, bool),
        **score_arrays("mjx", ret, success, length),
        "adapt_fn": np.frombuffer(adaptation_function(adapter, episodes, adapt_horizon), np.uint8),
    }
    if config.adapt_steps:
        adapt_env = run.task_set.make_env(families, config.goals * episodes)
        log(f"adapting every goal's params in MJX: {config.adapt_steps} updates of {episodes} episodes x "
            f"{adapt_horizon} steps, then scoring them")

        def score_adapted(params, tasks, rng):
            theta = per_task(params, n)
            phi = adapt(adapt_env, adapter.policy.apply, adapter.update, adapter.advantage_fn, theta,
                        jax.vmap(adapter.init_opt_state)(theta), tasks, rng, config.adapt_steps, adapt_horizon)
            return score(phi, tasks)

        ret, success, length, _ = run_jitted("MJX adaptation", score_adapted,
                                             (adapter.params, tasks, jax.random.PRNGKey(config.seed)), log)
        arrays.update(score_arrays("mjx_adapted", ret, success, length))
    hidden = [int(arrays[f"bias_{i}"].shape[0]) for i in range(sum(k.startswith("kernel_") for k in arrays) - 1)]
    arrays["meta"] = np.asarray(json.dumps({
        "format": FORMAT, "activation": "tanh", "hidden_sizes": hidden, "run_dir": str(Path(config.run_dir).resolve()),
        "algorithm": run.algorithm, "task_set": run.task_set_name, "seed": run.seed, "iteration": run.iteration,
        "split": config.split, "horizon": config.horizon,
        "adapt_episodes": episodes, "adapt_horizon": adapt_horizon, "adapt_steps": config.adapt_steps,
        "adapt_seed": config.seed, "jax_version": jax.__version__,
    }))
    with atomic_path(config.out_path) as tmp:
        np.savez(tmp, **arrays)
    log(f"wrote {config.out_path} in {time.perf_counter() - t0:.0f} s")
    return arrays


def main(argv: list[str] | None = None) -> None:
    """The command line: parses `argv`, exports, prints a summary line (MJX success per family)."""
    try:
        config = tyro.cli(ExportConfig, args=argv, prog="python -m mjx_maml.export", description=DESCRIPTION)
        cli.configure_process(config.compile_cache)
        arrays = export(config, lambda message: cli.status(PROG, message))
    except ValueError as err:
        cli.exit_with_error(PROG, err, 2)
    families = list(dict.fromkeys(arrays["goal_family"].tolist()))

    def rates(key):
        return ", ".join(f"{f} {100 * arrays[key][arrays['goal_family'] == f].mean():.0f}%" for f in families)

    adapted = f"; after {config.adapt_steps} adaptation updates: {rates('mjx_adapted_success')}" if config.adapt_steps else ""
    print(f"done: {config.out_path}; MJX success of the mean action: {rates('mjx_success')}{adapted}")


if __name__ == "__main__":
    main()
