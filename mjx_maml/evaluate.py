"""`python -m mjx_maml.evaluate`: meta-test a trained run, with a PPO-from-scratch baseline.

Loads `<run-dir>/config.json` and the newest checkpoint (`mjx_maml.runs`), then for every meta-test
family of the run's task set:

- the meta-learner: adapts theta for k = 0..K updates on the protocol's test tasks, each update on
  FRESH stochastic episodes of the current phi_k (rollout -> advantages -> the learner's update, for
  MAML-PPO `ppo_epochs` SGD steps at `inner_lr` on its estimator's PPO surrogate -> phi_{k+1}), and
  measures a deterministic (mean-action) episode of every phi_k (`mjx_maml.adaptation`).
- PPO from scratch (`mjx_maml.baseline`) on the same tasks, measured the same way.

All families, variants and steps of each method run as one jitted call. Which test tasks, and how the
results are summarised, is the protocol's (`mjx_maml.protocols`: "variants", the default, or
"metaworld", Meta-World's own evaluation).

Outputs in --out-dir (default `<run-dir>/eval`): `eval.json` (every number), `table.md` (Table II and
the per-step table), `adaptation.png` (Fig. 3) and `learning_curves.png` (Fig. 4).
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Literal

import envs.runtime
import jax
import jax.numpy as jnp
import numpy as np
import tyro

from mjx_maml import baseline, report
from mjx_maml.adaptation import Curve, update_curve
from mjx_maml.baseline import PPOConfig
from mjx_maml.protocols import PROTOCOLS, MetaWorldProtocol, Plan, VariantsProtocol
from mjx_maml.runs import Run, load_run

ProtocolName = Literal["variants", "metaworld"]


@dataclasses.dataclass(frozen=True)
class EvalConfig:
    """Meta-test evaluation of a run.

    Attributes:
      run_dir: the training run (its config.json and checkpoints/).
      out_dir: where eval.json, table.md and the figures go (default: <run_dir>/eval).
      protocol: "variants" or "metaworld" (see `mjx_maml.protocols`).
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
    protocol: ProtocolName = "variants"
    variants: int = 30
    adapt_steps: int = 5
    report_steps: tuple[int, ...] = ()
    episodes: int = 0
    horizon: int = 0
    seed: int = 0
    baseline: bool = True
    baseline_from: Path | None = None
    compile_cache: str = envs.runtime.default_compile_cache_dir()
    ppo: PPOConfig = PPOConfig()
    metaworld: MetaWorldProtocol = MetaWorldProtocol()

    def __post_init__(self):
        if self.protocol not in PROTOCOLS:
            raise ValueError(f"unknown protocol {self.protocol!r}; allowed: {', '.join(PROTOCOLS)}")
        VariantsProtocol(self.variants, self.adapt_steps)  # validates N and K
        for name in ("episodes", "horizon"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0 (0: the run's value); got {getattr(self, name)!r}")
        bad = [k for k in self.report_steps if not 0 <= k <= self.updates]
        if bad:
            raise ValueError(f"report_steps {bad} outside [0, {self.updates}] (the adaptation steps K of the protocol)")
        if self.ppo.variants and self.protocol != "variants":
            raise ValueError(f"ppo.variants must be 0 under {self.protocol!r}; got {self.ppo.variants}")

    @property
    def protocol_object(self) -> VariantsProtocol | MetaWorldProtocol:
        """The protocol with its settings."""
        return VariantsProtocol(self.variants, self.adapt_steps) if self.protocol == "variants" else self.metaworld

    @property
    def updates(self) -> int:
        """K: adaptation updates of the protocol."""
        return self.protocol_object.updates

    @property
    def steps(self) -> list[int]:
        return sorted(set(self.report_steps)) if self.report_steps else list(range(self.updates + 1))


def make_plan(config: EvalConfig, run: Run) -> Plan:
    """The protocol's test tasks and rollout sizes for `run`."""
    return config.protocol_object.plan(run.task_set, config.seed, config.episodes, config.horizon, run.config)


def ppo_variants(config: EvalConfig, plan: Plan) -> int:
    """Variants per family the PPO baseline trains on: `ppo.variants`, or all of the plan's (0)."""
    return config.ppo.variants or plan.per_family


def per_task(params, n: int):
    """`params` broadcast to a leading task axis of n."""
    return jax.tree.map(lambda x: jnp.broadcast_to(x, (n,) + x.shape), params)


def maml_curve(run: Run, env, eval_env, plan: Plan, rng: jax.Array, eval_steps: tuple[int, ...] | None = None) -> Curve:
    """The meta-learner's adaptation on every test task: `plan.updates` fresh-data updates of theta,
    evaluated after each count in `eval_steps` (default 0..K)."""
    adapter = run.learner.adapter(run.state)
    theta = per_task(adapter.params, jax.tree.leaves(plan.tasks)[0].shape[0])

    @jax.jit
    def run_all(theta, tasks, rng):
        return update_curve(env, eval_env, adapter.policy.apply, adapter.update, adapter.advantage_fn, theta,
                            jax.vmap(adapter.init_opt_state)(theta), tasks, rng, plan.updates, plan.horizon, eval_steps)

    return jax.device_get(run_all(theta, plan.tasks, rng))


def ppo_curve(run: Run, ppo: PPOConfig, env, eval_env, plan: Plan, rng: jax.Array, eval_steps: tuple[int, ...]) -> Curve:
    """PPO from scratch on every task of `plan`: max(ppo.steps) updates from independent random inits
    of the run's policy, evaluated after each count in `eval_steps`."""
    adapter = run.learner.adapter(run.state)
    optimizer = baseline.make_optimizer(ppo)
    update = baseline.make_ppo_update(adapter.policy, optimizer, run.config.ppo_epochs, run.config.clip)
    n = jax.tree.leaves(plan.tasks)[0].shape[0]

    @jax.jit
    def run_all(tasks, rng):
        init_rng, rollout_rng = jax.random.split(rng)
        params = baseline.init_params(adapter.policy, init_rng, n)
        return update_curve(env, eval_env, adapter.policy.apply, update, adapter.advantage_fn, params,
                            jax.vmap(optimizer.init)(params), tasks, rollout_rng, ppo.n_updates, plan.horizon, eval_steps)

    return jax.device_get(run_all(plan.tasks, rng))


def method_results(curve: Curve, steps: list[int], families: tuple[str, ...], config: EvalConfig) -> dict:
    """eval.json's block of one method: per-step estimates of success and return per family and "all"."""
    protocol = config.protocol_object
    per_step = [protocol.summarise(curve, k, families) for k in steps]
    out = {"steps": steps}
    for key in ("success", "return"):
        out[key] = {f: [s[key][f].to_json() for s in per_step] for f in (*families, "all")}
    return out


# eval.json entries that must agree for an earlier evaluation's PPO results to be reused.
BASELINE_KEYS = ("families", "variants_per_family", "ppo_variants_per_family", "episodes_per_update", "horizon", "protocol")


def reused_baseline(path: Path, result: dict) -> dict:
    """The "ppo" block of the eval.json at `path`, checked against this evaluation's `result`.

    Raises:
      ValueError: if the file is unreadable, has no PPO results, or was made with other settings.
    """
    try:
        earlier = json.loads(Path(path).read_text())
        ppo = earlier["ppo"]
    except (OSError, json.JSONDecodeError, KeyError) as err:
        raise ValueError(f"--baseline-from {path}: not an eval.json with PPO results ({err!r})") from err
    diffs = [k for k in BASELINE_KEYS if earlier.get(k) != result[k]]
    algorithm = result["run"]["algorithm"]
    earlier["run"].setdefault("algorithm", "maml")  # eval.json files from before the algorithm registry
    diffs += [f"run.{k}" for k in ("task_set", "seed", "algorithm", algorithm) if earlier["run"].get(k) != result["run"][k]]
    diffs += [f"config.{k}" for k in ("seed", "ppo") if earlier["config"].get(k) != result["config"][k]]
    if diffs:
        raise ValueError(f"--baseline-from {path}: made with other settings ({', '.join(diffs)} differ)")
    return ppo


def evaluate(config: EvalConfig) -> dict:
    """Runs the evaluation and writes its outputs; returns the eval.json dict."""
    t_start = time.perf_counter()
    run = load_run(config.run_dir)
    task_set = run.task_set
    families = tuple(task_set.test_families)
    plan = make_plan(config, run)
    env = task_set.make_env(families, plan.per_family * plan.episodes)
    eval_env = task_set.make_env(families, plan.per_family)
    if plan.horizon > env.episode_length:
        raise ValueError(f"horizon {plan.horizon} exceeds the env's episode_length {env.episode_length}")
    maml_rng, ppo_rng = jax.random.split(jax.random.PRNGKey(config.seed + 1))
    timings = {}
    t0 = time.perf_counter()
    maml = maml_curve(run, env, eval_env, plan, maml_rng, tuple(config.steps))
    timings["maml_s"] = time.perf_counter() - t0
    result = {
        "run": {"dir": str(run.dir), "task_set": run.task_set_name, "seed": run.seed, "iteration": run.iteration,
                "algorithm": run.algorithm, run.algorithm: json.loads(json.dumps(dataclasses.asdict(run.config)))},
        "config": json.loads(json.dumps(dataclasses.asdict(config), default=str)),
        "protocol": config.protocol,
        "families": list(families),
        "variants_per_family": plan.per_family,
        "ppo_variants_per_family": ppo_variants(config, plan) if config.baseline else None,
        "episodes_per_update": plan.episodes,
        "horizon": plan.horizon,
        "intervals": config.protocol_object.intervals,
        "maml": method_results(maml, config.steps, families, config),
    }
    result["maml"]["data"] = {
        "return": np.asarray(maml.data_return).mean(-1).tolist(), "success": np.asarray(maml.data_success).mean(-1).tolist()
    }
    if config.baseline and config.baseline_from:
        result["ppo"] = reused_baseline(config.baseline_from, result)
        result["ppo_reused_from"] = str(config.baseline_from)
    elif config.baseline:
        t0 = time.perf_counter()
        ppo_plan = plan.first_variants(len(families), ppo_variants(config, plan))
        ppo_steps = [s for s in sorted(set(config.steps) | set(config.ppo.steps)) if s <= config.ppo.n_updates]
        ppo = ppo_curve(run, config.ppo, task_set.make_env(families, ppo_plan.per_family * ppo_plan.episodes),
                        task_set.make_env(families, ppo_plan.per_family), ppo_plan, ppo_rng, tuple(ppo_steps))
        timings["ppo_s"] = time.perf_counter() - t0
        result["ppo"] = method_results(ppo, ppo_steps, families, config)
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
    report.write_report(result, run.metrics_path, out_dir)
    return result


def main(argv: list[str] | None = None) -> None:
    try:
        config = tyro.cli(EvalConfig, args=argv, prog="python -m mjx_maml.evaluate")
        envs.runtime.configure(compile_cache=config.compile_cache or None)
        result = evaluate(config)
        print(report.table2_markdown(result))
    except ValueError as err:
        print(f"mjx_maml.evaluate: error: {err}", file=sys.stderr)
        raise SystemExit(2) from err


if __name__ == "__main__":
    main()
