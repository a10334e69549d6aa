"""`python -m mjx_maml.evaluate`: meta-test a trained MAML-PPO run, with a PPO-from-scratch baseline.

Loads `<run-dir>/config.json` and the newest checkpoint, then for every meta-test family of the run's
task set:

- MAML-PPO: adapts theta for k = 0..K inner updates on unseen test variants, each update on FRESH
  stochastic episodes of the current phi_k (rollout -> advantages -> the run's inner update, i.e.
  `ppo_epochs` SGD steps at `inner_lr` on its estimator's PPO surrogate -> phi_{k+1}), and measures a
  deterministic (mean-action) episode of every phi_k (`mjx_maml.adaptation`).
- PPO from scratch (`mjx_maml.baseline`) on the same variants, measured the same way.

All families, variants and steps of each method run as one jitted call. Protocols:

- "variants" (default): N test variants per family (`TaskSet.sample(rng, "test", N)`), K updates of
  `episodes` episodes of `horizon` steps (default: the run's episodes_per_task and horizon). Success
  of a variant = success at any step of its episode; rates get Wilson intervals over the N variants,
  returns Student-t intervals over them.
- "metaworld": Meta-World's `metalearning_evaluation` (metaworld/evaluation.py, v3.1): the test
  classes' first `total_tasks_per_cls` (40) goals are dealt over `meta_batch_size` (20) sub-envs
  (`tasks[j::S]`, S = 20 / families, each sub-env cycling through its reshuffled share, as its
  pseudo-random task wrapper does); for each of `num_evals` (10) rounds every sub-env adapts from
  theta with `adaptation_steps` (1) updates of `adaptation_episodes` (10) full 500-step episodes, then
  `evaluation()` counts the first `evaluation_episodes` (3) deterministic episodes of each family to
  end under terminate-on-success (`stats.metaworld_counted_episodes`); returns are up to the
  success step. A family's result is the mean over rounds (Student-t interval over the rounds), the
  "all" row Meta-World's mean over families, per round.

Outputs in --out-dir (default `<run-dir>/eval`): `eval.json` (every number), `table.md` (Table II and
the per-step table), `adaptation.png` (Fig. 3) and `learning_curves.png` (Fig. 4).
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from pathlib import Path
from typing import Any, Literal

import envs  # noqa: F401  (sets XLA:CPU flags; must run before anything starts JAX's backends)
import jax
import jax.numpy as jnp
import numpy as np
import optax
import tyro

from mjx_maml import advantages, baseline, report, stats, suites
from mjx_maml.adaptation import Curve, update_curve
from mjx_maml.baseline import PPOConfig
from mjx_maml.checkpoint import Checkpointer
from mjx_maml.maml import MAMLConfig, TrainState, make_inner_sgd
from mjx_maml.policy import GaussianMLP

Protocol = Literal["variants", "metaworld"]
PROTOCOLS: tuple[str, ...] = ("variants", "metaworld")


@dataclasses.dataclass(frozen=True)
class MetaWorldProtocol:
    """Meta-World's meta-learning evaluation settings (defaults: its `metalearning_evaluation`).

    Attributes:
      num_evals: evaluation rounds, each on a fresh goal per sub-env.
      meta_batch_size: sub-envs over all test families (Meta-World's test vector env).
      total_tasks_per_cls: test goals per family dealt over its sub-envs.
      adaptation_steps: inner updates per round (K).
      adaptation_episodes: stochastic episodes per sub-env and update.
      evaluation_episodes: deterministic episodes counted per family and round.
      horizon: env steps per episode (Meta-World's max_path_length); --horizon overrides it.
    """

    num_evals: int = 10
    meta_batch_size: int = 20
    total_tasks_per_cls: int = 40
    adaptation_steps: int = 1
    adaptation_episodes: int = 10
    evaluation_episodes: int = 3
    horizon: int = 500

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, int) or value <= 0:
                raise ValueError(f"metaworld.{f.name} must be a positive integer; got {value!r}")


@dataclasses.dataclass(frozen=True)
class EvalConfig:
    """Meta-test evaluation of a run.

    Attributes:
      run_dir: the training run (its config.json and checkpoints/).
      out_dir: where eval.json, table.md and the figures go (default: <run_dir>/eval).
      protocol: "variants" or "metaworld" (see the module docstring).
      variants: N, test variants per family ("variants" protocol).
      adapt_steps: K, adaptation updates ("variants" protocol).
      report_steps: steps k in [0, K] reported in eval.json, the tables and Fig. 3 (empty: 0..K).
      episodes: stochastic episodes per variant and update (0: the run's episodes_per_task).
      horizon: env steps per episode (0: the run's horizon; metaworld.horizon under "metaworld").
      seed: seeds the variant draw, the rollouts' noise and the baseline's init.
      baseline: also run PPO from scratch on the same variants.
      baseline_from: an earlier eval.json of the same run config whose PPO results to reuse instead of
        training PPO again (PPO from scratch does not depend on the checkpoint): its variants, seed,
        episodes, horizon, protocol, PPO settings and the run's task set and algorithm settings must
        equal this evaluation's.
      compile_cache: JAX's persistent compilation cache directory (empty: off), so a re-evaluation
        of the same shapes skips MJX's minutes-long CPU compiles (default: $MJX_MAML_JAX_CACHE or
        ~/.cache/mjx_maml/jax, the tests' cache).
      ppo: the baseline's settings.
      metaworld: settings of the "metaworld" protocol.
    """

    run_dir: Path
    out_dir: Path | None = None
    protocol: Protocol = "variants"
    variants: int = 30
    adapt_steps: int = 5
    report_steps: tuple[int, ...] = ()
    episodes: int = 0
    horizon: int = 0
    seed: int = 0
    baseline: bool = True
    baseline_from: Path | None = None
    compile_cache: str = os.environ.get("MJX_MAML_JAX_CACHE", str(Path.home() / ".cache" / "mjx_maml" / "jax"))
    ppo: PPOConfig = PPOConfig()
    metaworld: MetaWorldProtocol = MetaWorldProtocol()

    def __post_init__(self):
        if self.protocol not in PROTOCOLS:
            raise ValueError(f"unknown protocol {self.protocol!r}; allowed: {', '.join(PROTOCOLS)}")
        if not isinstance(self.variants, int) or self.variants <= 0:
            raise ValueError(f"variants (N) must be a positive integer; got {self.variants!r}")
        if not isinstance(self.adapt_steps, int) or self.adapt_steps < 0:
            raise ValueError(f"adapt_steps (K) must be an integer >= 0; got {self.adapt_steps!r}")
        for name in ("episodes", "horizon"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0 (0: the run's value); got {getattr(self, name)!r}")
        bad = [k for k in self.report_steps if not 0 <= k <= self.updates]
        if bad:
            raise ValueError(f"report_steps {bad} outside [0, {self.updates}] (the adaptation steps K of the protocol)")
        if self.ppo.variants and self.protocol != "variants":
            raise ValueError(f"ppo.variants must be 0 under {self.protocol!r}; got {self.ppo.variants}")

    @property
    def updates(self) -> int:
        """K: adaptation updates of the protocol."""
        return self.adapt_steps if self.protocol == "variants" else self.metaworld.adaptation_steps

    @property
    def steps(self) -> list[int]:
        return sorted(set(self.report_steps)) if self.report_steps else list(range(self.updates + 1))


@dataclasses.dataclass(frozen=True)
class Run:
    """A trained run: its saved settings and the checkpoint's theta."""

    dir: Path
    task_set: str
    seed: int
    maml: MAMLConfig
    iteration: int
    params: Any


@dataclasses.dataclass(frozen=True)
class Plan:
    """What one protocol runs: N variants per family (tasks family-major), K updates of E x H steps."""

    tasks: Any
    per_family: int
    updates: int
    episodes: int
    horizon: int


def maml_config_from_json(saved: dict) -> MAMLConfig:
    return MAMLConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in saved.items()})


def load_run(run_dir: Path, suite_of=suites.resolve) -> tuple[Run, suites.Suite]:
    """Reads `run_dir`'s config.json and restores theta from its newest checkpoint.

    Raises:
      ValueError: naming the run dir, config file or checkpoint that is missing, unreadable or corrupt.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ValueError(f"run dir {run_dir} does not exist")
    config_path = run_dir / "config.json"
    try:
        saved = json.loads(config_path.read_text())
        maml = maml_config_from_json(saved["maml"])
        task_set, seed = saved["task_set"], saved["seed"]
    except FileNotFoundError as err:
        raise ValueError(f"run dir {run_dir} holds no run: {config_path} is missing") from err
    except (json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(f"{config_path} is not a training run's config.json: {err!r}") from err
    checkpoints = run_dir / "checkpoints"
    if not checkpoints.is_dir():
        raise ValueError(f"run dir {run_dir} has no checkpoints ({checkpoints} is missing)")
    suite = suite_of(task_set, seed)
    env = suite.make_env(tuple(suite.task_set.test_families), 1)
    policy = GaussianMLP(env.action_size, maml.hidden_sizes, maml.init_log_std)
    params = policy.init(jax.random.PRNGKey(0), jnp.zeros((env.observation_size,), jnp.float32))
    template = TrainState(params, optax.adam(maml.outer_lr).init(params), jax.random.PRNGKey(0), jnp.zeros((), jnp.int32))
    checkpointer = Checkpointer(checkpoints)
    try:
        state = checkpointer.restore_latest(template, context=f"evaluate {run_dir}")
    finally:
        checkpointer.close()
    return Run(run_dir, task_set, seed, maml, int(state.iteration), state.params), suite


def family_major(pool: Any, n_families: int, index: np.ndarray) -> Any:
    """Picks (F, N) per-family variant indices from a family-major pool of P variants per family."""
    per_family = jax.tree.leaves(pool)[0].shape[0] // n_families
    flat = (np.arange(n_families)[:, None] * per_family + index).reshape(-1)
    return jax.tree.map(lambda x: x[flat], pool)


def metaworld_indices(rng: np.random.Generator, n_families: int, protocol: MetaWorldProtocol, pool_size: int) -> np.ndarray:
    """(F, R * S) variant indices: round r, sub-env j at column r * S + j (Meta-World's task dealing).

    Sub-env j of a family holds goals tasks[j::S] of its first `total_tasks_per_cls`; each round it takes
    its next goal, reshuffling its share whenever a pass over it starts.
    """
    p = protocol
    if p.meta_batch_size % n_families:
        raise ValueError(f"metaworld.meta_batch_size {p.meta_batch_size} must divide over the {n_families} test families")
    sub_envs = p.meta_batch_size // n_families
    if p.total_tasks_per_cls > pool_size or p.total_tasks_per_cls % sub_envs:
        raise ValueError(
            f"metaworld.total_tasks_per_cls {p.total_tasks_per_cls} must be at most {pool_size} (the test goals "
            f"per family) and a multiple of the {sub_envs} sub-envs per family"
        )
    share = p.total_tasks_per_cls // sub_envs
    passes = -(-p.num_evals // share)
    out = np.empty((n_families, p.num_evals, sub_envs), np.int64)
    for f in range(n_families):
        for j in range(sub_envs):
            goals = np.arange(j, p.total_tasks_per_cls, sub_envs)
            out[f, :, j] = np.concatenate([rng.permutation(goals) for _ in range(passes)])[: p.num_evals]
    return out.reshape(n_families, -1)


def make_plan(config: EvalConfig, run: Run, task_set: Any) -> Plan:
    """The protocol's test tasks and rollout sizes."""
    families = tuple(task_set.test_families)
    if config.protocol == "variants":
        tasks = task_set.sample(jax.random.PRNGKey(config.seed), "test", config.variants)
        return Plan(tasks, config.variants, config.adapt_steps, config.episodes or run.maml.episodes_per_task,
                    config.horizon or run.maml.horizon)
    p = config.metaworld
    pool = task_set.test_tasks
    index = metaworld_indices(np.random.default_rng(config.seed), len(families), p, jax.tree.leaves(pool)[0].shape[0] // len(families))
    return Plan(family_major(pool, len(families), index), index.shape[1], p.adaptation_steps, p.adaptation_episodes,
                config.horizon or p.horizon)


def ppo_variants(config: EvalConfig, plan: Plan) -> int:
    """Variants per family the PPO baseline trains on: `ppo.variants`, or all of the plan's (0)."""
    return config.ppo.variants or plan.per_family


def first_variants(plan: Plan, n_families: int, n: int) -> Plan:
    """The plan restricted to the first `n` variants of every family (tasks stay family-major).

    Raises:
      ValueError: if `n` exceeds the plan's variants per family.
    """
    if n > plan.per_family:
        raise ValueError(f"ppo.variants {n} exceeds the {plan.per_family} variants per family being evaluated")
    index = np.tile(np.arange(n), (n_families, 1))
    return dataclasses.replace(plan, tasks=family_major(plan.tasks, n_families, index), per_family=n)


def advantage_fn(maml: MAMLConfig):
    return lambda obs, reward: advantages.task_advantages(obs, reward, maml.gamma, maml.gae_lambda, maml.baseline)


def maml_curve(run: Run, env, eval_env, plan: Plan, rng: jax.Array, eval_steps: tuple[int, ...] | None = None) -> Curve:
    """MAML-PPO adaptation of theta on every test variant: `plan.updates` fresh-data inner updates,
    evaluated after each count in `eval_steps` (default 0..K)."""
    policy = GaussianMLP(env.action_size, run.maml.hidden_sizes, run.maml.init_log_std)
    inner = make_inner_sgd(run.maml, policy, run.maml.ppo_epochs)
    n = jax.tree.leaves(plan.tasks)[0].shape[0]
    theta = jax.tree.map(lambda x: jnp.broadcast_to(x, (n,) + x.shape), run.params)

    @jax.jit
    def run_all(theta, tasks, rng):
        return update_curve(env, eval_env, policy.apply, lambda p, o, traj, adv: (inner(p, traj, adv), o),
                            advantage_fn(run.maml), theta, (), tasks, rng, plan.updates, plan.horizon, eval_steps)

    return jax.device_get(run_all(theta, plan.tasks, rng))


def ppo_curve(run: Run, ppo: PPOConfig, env, eval_env, plan: Plan, rng: jax.Array, eval_steps: tuple[int, ...]) -> Curve:
    """PPO from scratch on every task of `plan`: max(ppo.steps) updates from independent random inits,
    evaluated after each count in `eval_steps`."""
    policy = GaussianMLP(env.action_size, run.maml.hidden_sizes, run.maml.init_log_std)
    optimizer = baseline.make_optimizer(ppo)
    update = baseline.make_ppo_update(policy, optimizer, run.maml.ppo_epochs, run.maml.clip)
    n = jax.tree.leaves(plan.tasks)[0].shape[0]

    @jax.jit
    def run_all(tasks, rng):
        init_rng, rollout_rng = jax.random.split(rng)
        params = baseline.init_params(policy, init_rng, n, env.observation_size)
        return update_curve(env, eval_env, policy.apply, update, advantage_fn(run.maml), params,
                            jax.vmap(optimizer.init)(params), tasks, rollout_rng, ppo.n_updates, plan.horizon, eval_steps)

    return jax.device_get(run_all(plan.tasks, rng))


def summarize(curve: Curve, step: int, families: tuple[str, ...], config: EvalConfig) -> dict[str, dict[str, stats.Estimate]]:
    """{"success" | "return": {family | "all": Estimate}} of the deterministic episodes after `step` updates."""
    n_families = len(families)
    row = curve.eval_steps.index(step)
    success = np.asarray(curve.eval_success[row]).reshape(n_families, -1)
    if config.protocol == "variants":
        ret = np.asarray(curve.eval_return[row]).reshape(n_families, -1)
        out = {"success": {f: stats.rate_estimate(success[i]) for i, f in enumerate(families)},
               "return": {f: stats.mean_estimate(ret[i]) for i, f in enumerate(families)}}
        out["success"]["all"], out["return"]["all"] = stats.rate_estimate(success), stats.mean_estimate(ret)
        return out
    rounds = config.metaworld.num_evals
    shape = (n_families, rounds, -1)
    success, length = success.reshape(shape), np.asarray(curve.eval_length[row]).reshape(shape)
    ret = np.asarray(curve.eval_return_to_success[row]).reshape(shape)
    round_success, round_return = np.empty((n_families, rounds)), np.empty((n_families, rounds))
    for i in range(n_families):
        for r in range(rounds):
            sub_env, _ = stats.metaworld_counted_episodes(length[i, r], config.metaworld.evaluation_episodes)
            round_success[i, r], round_return[i, r] = success[i, r, sub_env].mean(), ret[i, r, sub_env].mean()
    out = {"success": {f: stats.mean_estimate(round_success[i]) for i, f in enumerate(families)},
           "return": {f: stats.mean_estimate(round_return[i]) for i, f in enumerate(families)}}
    out["success"]["all"], out["return"]["all"] = stats.mean_estimate(round_success.mean(0)), stats.mean_estimate(round_return.mean(0))
    return out


def section(curve: Curve, steps: list[int], families: tuple[str, ...], config: EvalConfig) -> dict:
    """eval.json's block of one method: per-step estimates and the stochastic data's mean return / success."""
    per_step = [summarize(curve, k, families, config) for k in steps]
    out = {"steps": steps}
    for key in ("success", "return"):
        out[key] = {f: [s[key][f].to_json() for s in per_step] for f in (*families, "all")}
    return out


# eval.json entries that must agree for an earlier evaluation's PPO results to be reused.
BASELINE_KEYS = ("families", "variants_per_family", "ppo_variants_per_family", "episodes_per_update", "horizon", "protocol")


def reused_baseline(path: Path, result: dict) -> dict:
    """The "ppo" section of the eval.json at `path`, checked against this evaluation's `result`.

    Raises:
      ValueError: if the file is unreadable, has no PPO results, or was made with other settings.
    """
    try:
        earlier = json.loads(Path(path).read_text())
        section = earlier["ppo"]
    except (OSError, json.JSONDecodeError, KeyError) as err:
        raise ValueError(f"--baseline-from {path}: not an eval.json with PPO results ({err!r})") from err
    diffs = [k for k in BASELINE_KEYS if earlier.get(k) != result[k]]
    diffs += [f"run.{k}" for k in ("task_set", "seed", "maml") if earlier["run"].get(k) != result["run"][k]]
    diffs += [f"config.{k}" for k in ("seed", "ppo") if earlier["config"].get(k) != result["config"][k]]
    if diffs:
        raise ValueError(f"--baseline-from {path}: made with other settings ({', '.join(diffs)} differ)")
    return section


def intervals(protocol: str) -> dict[str, str]:
    if protocol == "variants":
        return {"success": "Wilson score over variants", "return": "Student t over variants"}
    return {"success": "Student t over evaluation rounds", "return": "Student t over evaluation rounds"}


def evaluate(config: EvalConfig) -> dict:
    """Runs the evaluation and writes its outputs; returns the eval.json dict."""
    t_start = time.perf_counter()
    if config.compile_cache:
        jax.config.update("jax_compilation_cache_dir", config.compile_cache)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    run, suite = load_run(config.run_dir)
    families = tuple(suite.task_set.test_families)
    plan = make_plan(config, run, suite.task_set)
    env = suite.make_env(families, plan.per_family * plan.episodes)
    eval_env = suite.make_env(families, plan.per_family)
    if plan.horizon > env.episode_length:
        raise ValueError(f"horizon {plan.horizon} exceeds the env's episode_length {env.episode_length}")
    maml_rng, ppo_rng = jax.random.split(jax.random.PRNGKey(config.seed + 1))
    timings = {}
    t0 = time.perf_counter()
    maml = maml_curve(run, env, eval_env, plan, maml_rng, tuple(config.steps))
    timings["maml_s"] = time.perf_counter() - t0
    result = {
        "run": {"dir": str(run.dir), "task_set": run.task_set, "seed": run.seed, "iteration": run.iteration,
                "maml": json.loads(json.dumps(dataclasses.asdict(run.maml)))},
        "config": json.loads(json.dumps(dataclasses.asdict(config), default=str)),
        "protocol": config.protocol,
        "families": list(families),
        "variants_per_family": plan.per_family,
        "ppo_variants_per_family": ppo_variants(config, plan) if config.baseline else None,
        "episodes_per_update": plan.episodes,
        "horizon": plan.horizon,
        "intervals": intervals(config.protocol),
        "maml": section(maml, config.steps, families, config),
    }
    result["maml"]["data"] = {
        "return": np.asarray(maml.data_return).mean(-1).tolist(), "success": np.asarray(maml.data_success).mean(-1).tolist()
    }
    if config.baseline and config.baseline_from:
        result["ppo"] = reused_baseline(config.baseline_from, result)
        result["ppo_reused_from"] = str(config.baseline_from)
    elif config.baseline:
        t0 = time.perf_counter()
        ppo_plan = first_variants(plan, len(families), ppo_variants(config, plan))
        ppo_steps = [s for s in sorted(set(config.steps) | set(config.ppo.steps)) if s <= config.ppo.n_updates]
        ppo = ppo_curve(run, config.ppo, suite.make_env(families, ppo_plan.per_family * ppo_plan.episodes),
                        suite.make_env(families, ppo_plan.per_family), ppo_plan, ppo_rng, tuple(ppo_steps))
        timings["ppo_s"] = time.perf_counter() - t0
        result["ppo"] = section(ppo, ppo_steps, families, config)
        result["ppo"]["report_steps"] = list(config.ppo.steps)
        result["ppo"]["optimizer"], result["ppo"]["lr"] = config.ppo.optimizer, config.ppo.lr
        per_update = plan.episodes * plan.horizon
        result["ppo"]["training"] = {
            "env_steps": [(u + 1) * per_update for u in range(config.ppo.n_updates)],
            "return": np.asarray(ppo.data_return).mean(-1).tolist(),
            "success": np.asarray(ppo.data_success).mean(-1).tolist(),
        }
    out_dir = config.out_dir or run.dir / "eval"
    out_dir.mkdir(parents=True, exist_ok=True)
    timings["total_s"] = time.perf_counter() - t_start
    result["wall_clock"] = timings
    (out_dir / "eval.json").write_text(json.dumps(result, indent=2))
    report.write_report(result, run.dir / "metrics.jsonl", out_dir)
    return result


def main(argv: list[str] | None = None) -> None:
    try:
        config = tyro.cli(EvalConfig, args=argv, prog="python -m mjx_maml.evaluate")
        result = evaluate(config)
        print(report.table2_markdown(result))
    except ValueError as err:
        print(f"mjx_maml.evaluate: error: {err}", file=sys.stderr)
        raise SystemExit(2) from err


if __name__ == "__main__":
    main()
