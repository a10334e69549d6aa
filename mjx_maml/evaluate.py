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

The output directory and the run directory are checked before anything is computed (a bad --out-dir
fails at once with one line and exit code 2). Results are written as they are finished, each file
atomically (`mjx_maml.outputs`): eval.json (with `"complete": false`) and table.md after the
meta-learner's curve, then every file once the PPO baseline is done (`"complete": true`), so an
interrupted evaluation keeps what it finished. With `--ppo.chunk C` the baseline runs C updates
per compiled call and saves its state after each (`ppo_progress.npz`), `--time-budget` stops the call
between chunks (eval.json's "ppo_progress": what the baseline has measured so far) and `--resume`
continues it from there, keeping eval.json's meta-learner results (for capped GPU calls; bit for
bit). Progress (loading, compiling and running each method, per-family results) goes to stderr;
the table and a `done: ...` summary line to stdout.
An unreadable newest checkpoint is refused, naming the newest readable one for `--checkpoint`.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Literal

import tyro

from mjx_maml import cli, runs
from mjx_maml.baseline_config import OPTIMIZERS, PPOConfig
from mjx_maml.outputs import atomic_path, atomic_write_text, prepare_output_dir
from mjx_maml.protocol_config import PROTOCOL_SUMMARIES, MetaWorldSettings, VariantsSettings
from mjx_maml.validation import check_finite_fields

if TYPE_CHECKING:
    import jax

    from mjx_maml.adaptation import Curve
    from mjx_maml.protocols import MetaWorldProtocol, Plan, VariantsProtocol
    from mjx_maml.runs import Run

PROG = "mjx_maml.evaluate"
DESCRIPTION = (
    "Meta-test a trained run (adaptation per family and step), with a PPO-from-scratch baseline.\n\n"
    + cli.listing("Protocols (--protocol)", PROTOCOL_SUMMARIES) + "\n\n"
    + cli.listing("PPO optimisers (--ppo.optimizer)", OPTIMIZERS)
)
Log = Callable[[str], None]


def _quiet(message: str) -> None:
    """A `Log` that drops its lines."""

ProtocolName = Literal["variants", "metaworld"]


@dataclasses.dataclass(frozen=True)
class EvalConfig:
    """Meta-test evaluation of a run.

    Attributes:
      run_dir: the training run (its config.json and checkpoints/).
      out_dir: where eval.json, table.md and the figures go (default: <run_dir>/eval).
      protocol: "variants" or "metaworld" (listed above; `mjx_maml.protocols`).
      variants: N, test variants per family ("variants" protocol).
      adapt_steps: K, adaptation updates ("variants" protocol).
      split: "test" (the default: unseen variants, and the test families) or "train" (the
        meta-training families' variants: against "test", the generalisation gap) ("variants" protocol).
      report_steps: steps k in [0, K] reported in eval.json, the tables and Fig. 3 (empty: 0..K).
      episodes: stochastic episodes per variant and update (0: the run's episodes_per_task).
      horizon: env steps per episode (0: the run's horizon; metaworld.horizon under "metaworld").
      test_horizon: env steps of the deterministic episode that scores each step k (0: the horizon).
        The updates' episodes keep `horizon`: e.g. a policy meta-trained on 150-step episodes adapts
        on 150-step episodes and is scored over Meta-World's 500 (max_path_length; success is any
        step's, as Meta-World counts it).
      seed: seeds the variant draw, the rollouts' noise and the baseline's init.
      checkpoint: the checkpoint (its iteration) to evaluate; 0: the newest.
      baseline: also run PPO from scratch on the same variants.
      baseline_from: an earlier eval.json of the same run config whose PPO results to reuse instead of
        training PPO again: its variants, seed, episodes, horizon, protocol, PPO settings and the run's
        task set and algorithm settings must equal this evaluation's, and so must the checkpoint
        when the run standardises observations (PPO's policy uses the checkpoint's statistics;
        otherwise PPO from scratch does not depend on the checkpoint).
      impl: the envs' physics: "jax" (MJX), "warp" (MuJoCo Warp; needs `pip install
        'mjx_maml[warp]'`) or "auto" ("warp" on a GPU where warp-lang is installed, else "jax"),
        whichever the run trained on (envs/impls.py).
      mixed_step: how the batch envs step several families, "per-family", "union", "union-elliptic" or
        "auto" (as `TrainConfig.mixed_step`), whichever the run trained with.
      compile_cache: JAX's persistent compilation cache directory, so a re-evaluation of the same
        shapes skips MJX's minutes-long CPU compiles; "default": $MJX_MAML_JAX_CACHE or
        ~/.cache/mjx_maml/jax (the tests' cache); empty: off. A process-level setting: the command
        line applies it (`envs.runtime.configure`); `evaluate()` called from Python leaves the
        process's settings to its caller.
      inner_lr_scale: the meta-learner's adaptation steps at this multiple of the run's step sizes
        (its inner_lr, or its learned or CAVIA step sizes; SGD inner steps only): an ablation of
        the step's length at meta-test (1: the run's).
      inner_max_kl: the meta-learner's adaptation steps each shortened to this KL where they would
        move the policy further (as `MAMLConfig.inner_max_kl`; 0: uncapped; None: the run's; SGD
        inner steps only): an ablation of the step's length at meta-test.
      time_budget: wall-clock seconds for this call (0: none), counted from its start: the PPO
        baseline, run in chunks (`ppo.chunk`), starts no chunk that would end past it, and the call
        stops with eval.json holding the meta-learner's results (`"complete": false`) and the
        baseline's progress saved; `--resume` continues (for 10-minute GPU-machine calls).
      resume: continue the evaluation in the output dir that stopped at its time budget: its
        eval.json's meta-learner results are kept (not recomputed) and the PPO baseline goes on
        from its saved progress. Every option not given is the saved evaluation's (but out_dir,
        time_budget and compile_cache); one given must not change its settings (each differing one
        is named). An evaluation that is complete is left as it is.
      ppo: the baseline's settings.
      metaworld: settings of the "metaworld" protocol.
    """

    run_dir: Path
    out_dir: Path | None = None
    protocol: ProtocolName = "variants"
    variants: int = VariantsSettings.variants
    adapt_steps: int = VariantsSettings.adapt_steps
    split: Literal["test", "train"] = "test"
    report_steps: tuple[int, ...] = ()
    episodes: int = 0
    horizon: int = 0
    test_horizon: int = 0
    seed: int = 0
    checkpoint: int = 0
    baseline: bool = True
    baseline_from: Path | None = None
    compile_cache: str = "default"
    inner_lr_scale: float = 1.0
    inner_max_kl: float | None = None
    impl: Literal[cli.IMPL_CHOICES] = "auto"
    mixed_step: Literal[cli.MIXED_STEP_CHOICES] = "auto"
    time_budget: float = 0.0
    resume: bool = False
    ppo: PPOConfig = PPOConfig()
    metaworld: MetaWorldSettings = MetaWorldSettings()

    def __post_init__(self):
        check_finite_fields(self)
        if self.time_budget < 0:
            raise ValueError(f"time_budget must be >= 0 seconds (0: none); got {self.time_budget!r}")
        if self.time_budget and not (self.baseline and not self.baseline_from and self.ppo.chunk):
            raise ValueError(f"time_budget {self.time_budget:g} s needs --ppo.chunk N > 0 and a PPO baseline to "
                             "train (no --no-baseline or --baseline-from): the meta-learner's curve is one call")
        if self.protocol not in PROTOCOL_SUMMARIES:
            raise ValueError(f"unknown protocol {self.protocol!r}; allowed: {', '.join(PROTOCOL_SUMMARIES)}")
        VariantsSettings(self.variants, self.adapt_steps, self.split)  # validates N and K
        zero_means = {"episodes": "the run's value", "horizon": "the run's value", "test_horizon": "the horizon",
                      "checkpoint": "the newest"}
        for name, meaning in zero_means.items():
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0 (0: {meaning}); got {getattr(self, name)!r}")
        bad = [k for k in self.report_steps if not 0 <= k <= self.updates]
        if bad:
            raise ValueError(f"report_steps {bad} outside [0, {self.updates}] (the adaptation steps K of the protocol)")
        if self.impl not in cli.IMPL_CHOICES:
            raise ValueError(f"impl must be one of {', '.join(map(repr, cli.IMPL_CHOICES))}; got {self.impl!r}")
        if self.mixed_step not in cli.MIXED_STEP_CHOICES:
            raise ValueError(f"mixed_step must be one of {', '.join(map(repr, cli.MIXED_STEP_CHOICES))}; got {self.mixed_step!r}")
        if not self.inner_lr_scale > 0:
            raise ValueError(f"inner_lr_scale must be > 0 (1: the run's); got {self.inner_lr_scale!r}")
        if self.inner_max_kl is not None and not self.inner_max_kl >= 0:
            raise ValueError(f"inner_max_kl must be >= 0 (0: uncapped); got {self.inner_max_kl!r}")
        if self.ppo.variants and self.protocol != "variants":
            raise ValueError(f"ppo.variants must be 0 under {self.protocol!r}; got {self.ppo.variants}")
        if self.split != "test" and self.protocol == "metaworld":
            raise ValueError(f"split must be 'test' under 'metaworld' (Meta-World's test goals); got {self.split!r}")
        if self.episodes and self.protocol == "metaworld":
            raise ValueError(f"episodes must be 0 under 'metaworld' (metaworld.adaptation_episodes sets them); got {self.episodes}")

    @property
    def protocol_settings(self) -> VariantsSettings | MetaWorldSettings:
        """The chosen protocol's settings."""
        return VariantsSettings(self.variants, self.adapt_steps, self.split) if self.protocol == "variants" else self.metaworld

    @property
    def protocol_object(self) -> VariantsProtocol | MetaWorldProtocol:
        """The protocol with its settings (imports JAX)."""
        from mjx_maml import protocols

        return protocols.PROTOCOLS[self.protocol](**dataclasses.asdict(self.protocol_settings))

    @property
    def updates(self) -> int:
        """K: adaptation updates of the protocol."""
        return self.protocol_settings.updates

    @property
    def output_dir(self) -> Path:
        """Where the outputs go: `out_dir`, or `<run_dir>/eval`."""
        return self.out_dir or Path(self.run_dir) / "eval"

    @property
    def steps(self) -> list[int]:
        return sorted(set(self.report_steps)) if self.report_steps else list(range(self.updates + 1))


def make_plan(config: EvalConfig, run: Run) -> Plan:
    """The protocol's test tasks and rollout sizes for `run` (its test_horizon resolved: never 0)."""
    plan = config.protocol_object.plan(run.task_set, config.seed, config.episodes, config.horizon, run.config)
    return dataclasses.replace(plan, test_horizon=config.test_horizon or plan.horizon)


def ppo_variants(config: EvalConfig, plan: Plan) -> int:
    """Variants per family the PPO baseline trains on: `ppo.variants`, or all of the plan's (0)."""
    return config.ppo.variants or plan.per_family


def per_task(params, n: int):
    """`params` broadcast to a leading task axis of n."""
    import jax
    import jax.numpy as jnp

    return jax.tree.map(lambda x: jnp.broadcast_to(x, (n,) + x.shape), params)


def run_jitted(label: str, fn: Callable, args: tuple, log: Log = _quiet) -> Any:
    """Compiles `fn` for `args`, runs it and fetches the result to the host, logging each stage."""
    import jax

    t0 = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    t1 = time.perf_counter()
    log(f"{label}: compiled in {t1 - t0:.1f} s; running")
    result = jax.device_get(compiled(*args))
    log(f"{label}: ran in {time.perf_counter() - t1:.1f} s")
    return result


def scaled_adapter(run: Run, step_scale: float, max_kl: float | None = None):
    """The run's adapter, its steps `step_scale` times as long and capped at KL `max_kl` (a learner's
    `adapter(state, step_scale=..., max_kl=...)`; 1 and None: `adapter(state)`, which every learner has).

    Raises:
      ValueError: if the learner's adapter takes no step scale or cap, or refuses this one.
    """
    asked = {}
    if step_scale != 1.0:
        asked["step_scale"] = step_scale
    if max_kl is not None:
        asked["max_kl"] = max_kl
    option = {"step_scale": "inner_lr_scale", "max_kl": "inner_max_kl"}
    takes = inspect.signature(run.learner.adapter).parameters
    for name, value in asked.items():
        if name not in takes:
            raise ValueError(f"{option[name]} {value}: the {run.algorithm!r} learner's adapter takes no {name}")
    return run.learner.adapter(run.state, **asked)


def maml_curve(run: Run, env, eval_env, plan: Plan, rng: jax.Array, eval_steps: tuple[int, ...] | None = None,
               log: Log = _quiet, step_scale: float = 1.0, max_kl: float | None = None) -> Curve:
    """The meta-learner's adaptation on every test task: `plan.updates` fresh-data updates of theta,
    evaluated after each count in `eval_steps` (default 0..K), the steps `step_scale` times the
    run's length and capped at KL `max_kl` (`EvalConfig.inner_lr_scale`, `inner_max_kl`; 1 and
    None: the learner's adapter as it is)."""
    import jax

    from mjx_maml.adaptation import update_curve

    adapter = scaled_adapter(run, step_scale, max_kl)
    n = jax.tree.leaves(plan.tasks)[0].shape[0]
    theta = per_task(adapter.params, n)

    def run_all(theta, tasks, rng):
        return update_curve(env, eval_env, adapter.policy.apply, adapter.update, adapter.advantage_fn, theta,
                            jax.vmap(adapter.init_opt_state)(theta), tasks, rng, plan.updates, plan.horizon, eval_steps,
                            plan.test_horizon)

    log(f"{run.algorithm} curve: compiling one call over {n} tasks, {plan.updates} updates of {plan.episodes} "
        f"episodes x {plan.horizon} steps, each scored by a {plan.test_horizon}-step episode")
    return run_jitted(f"{run.algorithm} curve", run_all, (theta, plan.tasks, rng), log)


PPO_PROGRESS = "ppo_progress.npz"  # in the output dir: a chunked PPO baseline's state after its last chunk


class PPOStopped(Exception):
    """The chunked PPO baseline stopped at the time budget; its progress file holds `updates_done`,
    `curve` what it has measured so far (the evaluated counts below the scan steps done, the first
    `updates_done` updates' rollouts): final numbers, which the resumed baseline repeats bit for bit."""

    def __init__(self, updates_done: int, updates: int, curve: Curve):
        super().__init__(f"PPO baseline at update {updates_done} of {updates}")
        self.updates_done, self.updates, self.curve = updates_done, updates, curve


def ppo_curve(run: Run, ppo: PPOConfig, env, eval_env, plan: Plan, rng: jax.Array, eval_steps: tuple[int, ...],
              log: Log = _quiet, progress: Path | None = None, fingerprint: str = "",
              deadline: float | None = None) -> Curve:
    """PPO from scratch on every task of `plan`: max(ppo.steps) updates from independent random inits
    of the run's policy, evaluated after each count in `eval_steps`.

    With `ppo.chunk` = C > 0 the U + 1 scan steps run C per compiled call, the state after each call
    saved to `progress` (with `fingerprint`, the evaluation's settings); a progress file of the same
    fingerprint is continued from, so a stopped baseline resumes where it was, bit for bit. Before a
    chunk that would end past `deadline` (time.perf_counter() seconds, from the last chunk's duration)
    it raises PPOStopped; at least one chunk runs per call.
    """
    import jax
    import jax.numpy as jnp
    import numpy as np

    from mjx_maml import baseline
    from mjx_maml.adaptation import check_eval_steps, curve_of, curve_steps, update_curve, update_keys

    adapter = run.learner.adapter(run.state)
    optimizer = baseline.make_optimizer(ppo)
    update = baseline.make_ppo_update(adapter.policy, optimizer, ppo.epochs, ppo.clip)
    n, n_updates = jax.tree.leaves(plan.tasks)[0].shape[0], ppo.n_updates
    what = (f"{n} tasks, {n_updates} updates ({ppo.optimizer}, lr {ppo.lr}) of {plan.episodes} episodes x "
            f"{plan.horizon} steps")

    def start(rng):
        """((params, opt_state) of the N fresh policies, the rollouts' PRNGKey)."""
        init_rng, rollout_rng = jax.random.split(rng)
        params = baseline.init_params(adapter.policy, init_rng, n)
        return (params, jax.vmap(optimizer.init)(params)), rollout_rng

    if not ppo.chunk:
        def run_all(tasks, rng):
            (params, opt_state), rollout_rng = start(rng)
            return update_curve(env, eval_env, adapter.policy.apply, update, adapter.advantage_fn, params, opt_state,
                                tasks, rollout_rng, n_updates, plan.horizon, eval_steps, plan.test_horizon)

        log(f"PPO baseline: compiling one call over {what}")
        return run_jitted("PPO baseline", run_all, (plan.tasks, rng), log)

    eval_steps = check_eval_steps(n_updates, eval_steps)
    chunks = -(-(n_updates + 1) // ppo.chunk)
    carry, rollout_rng = jax.jit(start)(rng)
    keys = update_keys(rollout_rng, n_updates)
    keys = jnp.concatenate([keys, jnp.repeat(keys[-1:], chunks * ppo.chunk - len(keys), axis=0)])  # pads past U
    treedef = jax.tree.structure(carry)
    outputs, done = [], 0
    if progress is not None and progress.exists():
        with np.load(progress) as saved:
            if not same_settings(str(saved["fingerprint"]), fingerprint):
                log(f"PPO baseline: {progress} holds another evaluation's progress; starting from update 0")
            else:
                done = int(saved["chunks_done"])
                carry = jax.tree.unflatten(treedef, [jnp.asarray(saved[f"carry_{i}"]) for i in range(treedef.num_leaves)])
                outputs = [saved[f"out_{i}"] for i in range(int(saved["n_outputs"]))]
                log(f"PPO baseline: resumed from {progress} at update {min(done * ppo.chunk, n_updates)} of {n_updates}")

    def chunk(carry, tasks, keys, counts):
        carry, measured, data = curve_steps(env, eval_env, adapter.policy.apply, update, adapter.advantage_fn, carry,
                                            tasks, keys, counts, n_updates, plan.horizon, eval_steps, plan.test_horizon)
        return carry, (*measured, *data)

    log(f"PPO baseline: compiling chunks of {ppo.chunk} updates over {what}")
    t0 = time.perf_counter()
    counts = jnp.arange(ppo.chunk, dtype=jnp.int32)
    compiled = jax.jit(chunk).lower(carry, plan.tasks, keys[:ppo.chunk], counts).compile()
    log(f"PPO baseline: compiled in {time.perf_counter() - t0:.1f} s; running {chunks - done} of {chunks} chunks")

    def measured(scanned: int) -> Curve:
        """What counts 0 .. scanned - 1 measured: their eval steps, their min(scanned, U) updates."""
        return curve_of(tuple(s for s in eval_steps if s < scanned), min(scanned, n_updates),
                        tuple(outputs[:-2]), tuple(outputs[-2:]))

    last = 0.0
    for i in range(done, chunks):
        at, end = i * ppo.chunk, min((i + 1) * ppo.chunk, n_updates)  # this chunk's counts, its last update
        if deadline is not None and i > done and time.perf_counter() + last > deadline:
            raise PPOStopped(min(at, n_updates), n_updates, measured(at))
        t0 = time.perf_counter()
        carry, out = compiled(carry, plan.tasks, keys[at:at + ppo.chunk], counts + at)
        out = jax.device_get(out)
        outputs = [np.asarray(o) for o in out] if not outputs else [np.concatenate([a, b]) for a, b in zip(outputs, out)]
        if progress is not None:
            leaves = {f"carry_{j}": np.asarray(x) for j, x in enumerate(jax.tree.leaves(jax.device_get(carry)))}
            with atomic_path(progress) as tmp:
                np.savez(tmp, fingerprint=fingerprint, chunks_done=i + 1, n_outputs=len(outputs), **leaves,
                         **{f"out_{j}": o for j, o in enumerate(outputs)})
        last = time.perf_counter() - t0
        log(f"PPO baseline: chunk {i + 1} of {chunks} (updates {at}-{max(at, end)}) in {last:.1f} s"
            + (f", rollout success {outputs[-1][end - 1].mean():.3f} at its last update" if end > at else ""))
    log("PPO baseline: ran every chunk")
    return measured(chunks * ppo.chunk)


def ppo_results(curve: Curve, config: EvalConfig, plan: Plan, families: tuple[str, ...]) -> dict:
    """eval.json's "ppo" block (or, for a baseline stopped at its budget, what "ppo_progress" holds of it):
    `method_results` at the curve's evaluated counts, per variant, the reported counts among them, the
    optimizer, and the training curve: each update's env steps per task and its rollouts' mean return and
    success over all tasks and per family ("by_family")."""
    import numpy as np

    steps = list(curve.eval_steps)
    out = method_results(curve, steps, families, config)
    out["per_variant"] = per_variant(curve, steps, plan)
    out["report_steps"] = [s for s in config.ppo.steps if s in steps]
    out["optimizer"], out["lr"] = config.ppo.optimizer, config.ppo.lr
    data = {"return": np.asarray(curve.data_return), "success": np.asarray(curve.data_success)}  # (U, N)
    per_family = {k: v.reshape(len(v), len(families), plan.per_family).mean(-1) for k, v in data.items()}
    out["training"] = {
        "env_steps": [(u + 1) * plan.episodes * plan.horizon for u in range(len(data["return"]))],
        **{k: v.mean(-1).tolist() for k, v in data.items()},
        "by_family": {f: {k: v[:, i].tolist() for k, v in per_family.items()} for i, f in enumerate(families)},
    }
    return out


def method_results(curve: Curve, steps: list[int], families: tuple[str, ...], config: EvalConfig) -> dict:
    """eval.json's block of one method: per-step estimates of success and return per family and "all"."""
    protocol = config.protocol_object
    per_step = [protocol.summarise(curve, k, families) for k in steps]
    out = {"steps": steps}
    for key in ("success", "return"):
        out[key] = {f: [s[key][f].to_json() for s in per_step] for f in (*families, "all")}
    return out


def per_variant(curve: Curve, steps: list[int], plan: Plan) -> list[dict]:
    """eval.json's per-variant record of one method, in the plan's (family-major) task order: each
    variant's family, Meta-World's `rand_vec` (object / goal positions, metres) and its deterministic
    episode's success and return after each of `steps` updates: which variants a method misses."""
    import numpy as np

    rows = [curve.eval_steps.index(k) for k in steps]
    success, ret = np.asarray(curve.eval_success)[rows], np.asarray(curve.eval_return)[rows]
    rand_vec = np.asarray(plan.tasks.rand_vec)
    return [{"family": plan.families[i // plan.per_family], "rand_vec": [round(float(x), 6) for x in rand_vec[i]],
             "success": success[:, i].tolist(), "return": [round(float(x), 3) for x in ret[:, i]]}
            for i in range(len(rand_vec))]


# eval.json entries that must agree for an earlier evaluation's PPO results to be reused.
BASELINE_KEYS = ("families", "variants_per_family", "ppo_variants_per_family", "episodes_per_update", "horizon",
                 "test_horizon", "protocol")


def reused_baseline(path: Path, result: dict) -> dict:
    """The "ppo" block of the eval.json at `path`, checked against this evaluation's `result`.

    Raises:
      ValueError: if the file is unreadable, has no PPO results, or was made with other settings.
    """
    try:
        earlier = json.loads(Path(path).read_text())
        ppo, run, config = earlier["ppo"], earlier["run"], earlier["config"]
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(f"--baseline-from {path}: not an eval.json with PPO results ({err!r})") from err
    algorithm = result["run"]["algorithm"]
    run = runs.upgraded({"algorithm": "maml", **run})  # eval.json files from before the algorithm registry
    # eval.json files from before PPOConfig's epochs and clip ran PPO with the run's
    earlier_ppo = {"epochs": run.get(algorithm, {}).get("ppo_epochs"), "clip": run.get(algorithm, {}).get("clip"),
                   "chunk": 0, **config["ppo"]}  # and before PPOConfig.chunk (one call)
    earlier.setdefault("test_horizon", earlier.get("horizon"))  # eval.json files from before test_horizon
    diffs = [k for k in BASELINE_KEYS if earlier.get(k) != result[k]]
    diffs += [f"run.{k}" for k in ("task_set", "seed", "algorithm", algorithm) if run.get(k) != result["run"][k]]
    diffs += ["config.seed"] * (config.get("seed") != result["config"]["seed"])
    diffs += ["config.ppo"] * (earlier_ppo != result["config"]["ppo"])
    if result["run"][algorithm].get("normalize_obs") and run.get("iteration") != result["run"]["iteration"]:
        diffs.append("run.iteration (the checkpoint: PPO's policy uses its observation statistics)")
    if diffs:
        raise ValueError(f"--baseline-from {path}: made with other settings ({', '.join(diffs)} differ)")
    return ppo


# What may differ between an evaluation and its --resume: the call's own settings, and what it computes.
PER_CALL_CONFIG = ("out_dir", "time_budget", "resume", "compile_cache")
# EvalConfig fields added after evaluations were saved -> the value such an evaluation ran with.
ADDED_CONFIG = {"inner_max_kl": None}
COMPUTED = ("complete", "wall_clock", "maml", "ppo", "ppo_progress", "ppo_reused_from")


def settings_view(result: dict) -> dict:
    """eval.json's settings: all but what it computed and the call's own config entries, the run's
    settings `runs.upgraded` and the config's `ADDED_CONFIG` filled in (an evaluation saved before a
    setting existed reads as the one it was)."""
    view = {k: v for k, v in result.items() if k not in COMPUTED}
    config = {**ADDED_CONFIG, **result["config"]}
    return {**view, "run": runs.upgraded(result["run"]),
            "config": {k: v for k, v in config.items() if k not in PER_CALL_CONFIG}}


def same_settings(fingerprint: str, now: str) -> bool:
    """Whether a PPO progress file's `fingerprint` (a `settings_view` as JSON) names the settings `now`."""
    try:
        return settings_view(json.loads(fingerprint)) == json.loads(now)
    except (json.JSONDecodeError, TypeError, KeyError, AttributeError):
        return fingerprint == now


def resumed_result(out_dir: Path, result: dict) -> dict:
    """The eval.json in `out_dir` that this evaluation (`result`, its settings) resumes.

    Raises:
      ValueError: no or an unreadable eval.json, or one made with other settings (each named).
    """
    path = out_dir / "eval.json"
    try:
        earlier = json.loads(path.read_text())
        before = settings_view(earlier)
    except (OSError, json.JSONDecodeError, KeyError, TypeError, AttributeError) as err:
        raise ValueError(f"--resume: no evaluation to continue in {out_dir} ({path}: {err!r})") from err
    now = settings_view(result)
    flat_before, flat_now = cli.flatten(before), cli.flatten(now)
    diffs = [f"{k}: saved {flat_before.get(k)!r}, now {flat_now.get(k)!r}"
             for k in sorted(set(flat_before) | set(flat_now)) if flat_before.get(k) != flat_now.get(k)]
    if diffs:
        raise ValueError(f"--resume with settings that differ from the evaluation in {out_dir}: " + "; ".join(diffs))
    return earlier


def family_lines(label: str, section: dict, families: list[str]) -> list[str]:
    """One progress line per family (and "all"): success and mean return after each reported step."""
    return [f"{label} {f}: success (return) " + ", ".join(f"k={k} {100 * success['mean']:.1f}% ({ret['mean']:.1f})"
                                         for k, success, ret in zip(section["steps"], section["success"][f],
                                                                    section["return"][f]))
            for f in (*families, "all")]


def write_outputs(result: dict, run: Run, out_dir: Path, figures: bool) -> list[Path]:
    """eval.json and table.md (and the figures if `figures`) in `out_dir`, each written atomically."""
    from mjx_maml import report

    atomic_write_text(out_dir / "eval.json", json.dumps(result, indent=2))
    return [out_dir / "eval.json", *report.write_report(result, run.metrics_path, out_dir, figures=figures)]


def evaluate(config: EvalConfig, log: Log = _quiet) -> dict:
    """Runs the evaluation and writes its outputs as they are finished; returns the eval.json dict.

    `log` receives the progress lines (loading, compiling and running each method, its per-family
    results, the files written). Process-level settings (XLA flags, the compilation cache) are the
    caller's: `envs.runtime.configure()` first, as `main` does.

    Raises:
      ValueError: a missing run dir or config, an output dir that cannot be written (both before any
        computation), an unusable --baseline-from or a --resume with nothing to continue or other
        settings (before the meta-learner's curve), an unreadable checkpoint, or settings the run's
        env cannot take.
    """
    t_start = time.perf_counter()
    runs.read_config(config.run_dir)
    out_dir = prepare_output_dir(config.output_dir)
    if config.resume and not (out_dir / "eval.json").is_file():  # before the run is loaded
        raise ValueError(f"--resume: no evaluation to continue in {out_dir} ({out_dir / 'eval.json'} is missing)")
    cli.import_envs()
    import envs.task_sets
    import jax
    import numpy as np

    which = f"checkpoint {config.checkpoint}" if config.checkpoint else "newest checkpoint"
    log(f"loading the run in {config.run_dir} ({which})")
    run = runs.load_run(config.run_dir, config.checkpoint, impl=config.impl, mixed_step=config.mixed_step)
    task_set = run.task_set
    plan = make_plan(config, run)
    families = plan.families
    env = task_set.make_env(families, plan.per_family * plan.episodes)
    eval_env = task_set.make_env(families, plan.per_family)
    for name, steps in (("horizon", plan.horizon), ("test_horizon", plan.test_horizon)):
        if steps > env.episode_length:
            raise ValueError(f"{name} {steps} exceeds the env's episode_length {env.episode_length}")
    log(f"{run.algorithm} run {run.dir}, task set {run.task_set_name}, iteration {run.iteration}; protocol "
        f"{config.protocol}: {len(families)} {config.split if config.protocol == 'variants' else 'test'} families x {plan.per_family} variants, {plan.updates} updates")
    maml_rng, ppo_rng = jax.random.split(jax.random.PRNGKey(config.seed + 1))
    result = {
        "complete": False,
        "run": {"dir": str(run.dir), "task_set": run.task_set_name, "seed": run.seed, "iteration": run.iteration,
                "algorithm": run.algorithm, run.algorithm: json.loads(json.dumps(dataclasses.asdict(run.config)))},
        "config": json.loads(json.dumps(dataclasses.asdict(config), default=str)),
        "impl": envs.task_sets.impl_of(task_set),  # the physics used (config.impl may say "auto")
        "mixed_step": envs.task_sets.mixed_step_of(task_set),
        "protocol": config.protocol,
        "families": list(families),
        "variants_per_family": plan.per_family,
        "ppo_variants_per_family": ppo_variants(config, plan) if config.baseline else None,
        "episodes_per_update": plan.episodes,
        "horizon": plan.horizon,
        "test_horizon": plan.test_horizon,
        "intervals": config.protocol_settings.intervals,
    }
    reused = reused_baseline(config.baseline_from, result) if config.baseline and config.baseline_from else None
    earlier = resumed_result(out_dir, result) if config.resume else None
    if earlier is not None and earlier["complete"]:
        log(f"nothing to do: the evaluation in {out_dir} is complete")
        return earlier
    timings = result["wall_clock"] = {}
    if earlier is not None:  # the meta-learner's results of the call that stopped
        result["maml"], timings["maml_s"] = earlier["maml"], earlier["wall_clock"]["maml_s"]
        log(f"resuming the evaluation in {out_dir}: the {run.algorithm} results of its eval.json are kept")
    else:
        t0 = time.perf_counter()
        maml = maml_curve(run, env, eval_env, plan, maml_rng, tuple(config.steps), log, config.inner_lr_scale,
                          config.inner_max_kl)
        timings["maml_s"] = time.perf_counter() - t0
        result["maml"] = method_results(maml, config.steps, families, config)
        result["maml"]["per_variant"] = per_variant(maml, config.steps, plan)
        result["maml"]["data"] = {"return": np.asarray(maml.data_return).mean(-1).tolist(),
                                  "success": np.asarray(maml.data_success).mean(-1).tolist()}
    for line in family_lines(run.algorithm, result["maml"], result["families"]):
        log(line)
    if reused is not None:
        result["ppo"] = reused
        result["ppo_reused_from"] = str(config.baseline_from)
    elif config.baseline:
        timings["total_s"] = time.perf_counter() - t_start
        write_outputs(result, run, out_dir, figures=False)
        log(f"wrote {out_dir / 'eval.json'} and table.md (\"complete\": false until the PPO baseline is done)")
        t0 = time.perf_counter()
        ppo_plan = plan.first_variants(len(families), ppo_variants(config, plan))
        ppo_steps = [s for s in sorted(set(config.steps) | set(config.ppo.steps)) if s <= config.ppo.n_updates]
        progress = out_dir / PPO_PROGRESS
        if earlier is None:
            progress.unlink(missing_ok=True)  # a fresh evaluation's baseline starts from update 0
        deadline = t_start + config.time_budget if config.time_budget else None
        try:
            ppo = ppo_curve(run, config.ppo, task_set.make_env(families, ppo_plan.per_family * ppo_plan.episodes),
                            task_set.make_env(families, ppo_plan.per_family), ppo_plan, ppo_rng, tuple(ppo_steps), log,
                            progress, json.dumps(settings_view(result), sort_keys=True), deadline)
        except PPOStopped as stop:
            result["ppo_progress"] = {"updates_done": stop.updates_done, "updates": stop.updates, "file": str(progress),
                                      **ppo_results(stop.curve, config, ppo_plan, families)}
            timings["total_s"] = time.perf_counter() - t_start
            write_outputs(result, run, out_dir, figures=False)
            log(f"stopped at the time budget ({config.time_budget:g} s): {stop}, saved in {progress}; "
                f"eval.json holds the {run.algorithm} results (\"complete\": false); continue with --resume")
            return result
        timings["ppo_s"] = time.perf_counter() - t0 + (earlier or {}).get("wall_clock", {}).get("ppo_s", 0.0)
        result["ppo"] = ppo_results(ppo, config, ppo_plan, families)
        for line in family_lines("PPO", result["ppo"], result["families"]):
            log(line)
    result["complete"] = True
    timings["total_s"] = time.perf_counter() - t_start
    written = write_outputs(result, run, out_dir, figures=True)
    (out_dir / PPO_PROGRESS).unlink(missing_ok=True)  # the baseline is in eval.json now
    log(f"wrote {', '.join(p.name for p in written)} in {out_dir}")
    return result


def summary_line(result: dict, out_dir: Path) -> str:
    """`done: ...`: the run and checkpoint evaluated, the final success rates over all evaluated
    families (the test families, or the training ones with `--split train`), where the outputs are
    and the wall-clock."""
    from mjx_maml import report

    parts = [f"{label} {100 * report.at_step(result[section], 'success', 'all', step)['mean']:.1f}%"
             for label, section, step in report.table2_sections(result)]
    split = result["config"]["split"] if result["protocol"] == "variants" else "test"
    return (f"done: {result['run']['dir']} (iteration {result['run']['iteration']}) on {len(result['families'])} {split} "
            f"families, success over all: {', '.join(parts)}; outputs in {out_dir} "
            f"({result['wall_clock']['total_s']:.0f} s)")


def parse_args(argv: list[str] | None) -> EvalConfig:
    """The EvalConfig of a command line (default sys.argv). With --resume, every option not given is
    the stopped evaluation's (its eval.json's config) but those of `PER_CALL_CONFIG`, so `--run-dir R
    [--out-dir D] --resume --time-budget S` continues it.

    Raises:
      ValueError: an invalid value or an unreadable eval.json; SystemExit: for --help and unknown options.
    """
    argv = sys.argv[1:] if argv is None else argv
    run_dir, out_dir, default = cli.option_value(argv, "--run-dir"), cli.option_value(argv, "--out-dir"), None
    saved = Path(out_dir) if out_dir else Path(run_dir) / "eval" if run_dir else None
    if "--resume" in argv and saved is not None and (saved / "eval.json").is_file():  # none: evaluate() names it
        default = cli.with_saved_options(EvalConfig(run_dir=Path(run_dir or ".")), saved / "eval.json", PER_CALL_CONFIG,
                                         key="config")
    return tyro.cli(EvalConfig, args=argv, default=default, prog="python -m mjx_maml.evaluate", description=DESCRIPTION)


def main(argv: list[str] | None = None) -> None:
    """The command line: parses `argv` (default sys.argv), evaluates, prints Table II and a summary line."""
    try:
        config = parse_args(argv)
        cli.configure_process(config.compile_cache)
        result = evaluate(config, lambda message: cli.status(PROG, message))
    except ValueError as err:
        cli.exit_with_error(PROG, err, 2)
    except KeyboardInterrupt:
        cli.status(PROG, "interrupted; eval.json in the output dir holds what finished "
                         "(its \"complete\" says whether all did)")
        raise SystemExit(130) from None
    from mjx_maml import report

    print(report.table2_markdown(result))
    if result["complete"]:
        print(summary_line(result, config.output_dir))
    else:
        progress = result["ppo_progress"]
        print(f"stopped at the time budget ({config.time_budget:g} s): PPO baseline at update {progress['updates_done']} "
              f"of {progress['updates']}; continue with --resume; outputs in {config.output_dir}")


if __name__ == "__main__":
    main()
