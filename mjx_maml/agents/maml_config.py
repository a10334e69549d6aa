"""MAML-PPO's settings: `MAMLConfig`, validated on construction, and its named presets.

A plain-Python module (no JAX import), so command lines can parse and validate settings, and answer
`--help`, before JAX starts.
"""

from __future__ import annotations

import dataclasses
from typing import Literal, get_args

from mjx_maml.validation import check_finite_fields

Estimator = Literal["lvc", "naive", "dice"]
Baseline = Literal["linear", "linear_std", "time", "value"]
InnerStep = Literal["sgd", "kl"]
OuterStep = Literal["ppo", "trpo"]
ESTIMATORS: tuple[str, ...] = get_args(Estimator)
BASELINES: tuple[str, ...] = get_args(Baseline)
INNER_STEPS: tuple[str, ...] = get_args(InnerStep)
OUTER_STEPS: tuple[str, ...] = get_args(OuterStep)


@dataclasses.dataclass(frozen=True)
class MAMLConfig:
    """Hyper-parameters of MAML-PPO. The defaults are the configuration chosen by measurement
    (benchmarks/RESULTS.md §11: inner SGD at 0.1, one step; TRPO outer step; standardised
    observations, a small-gain mean head and an initial action std of 0.5; the standardised linear
    baseline); `PAPER_SETTINGS` are the seed paper's Table I.

    Sampling:
      meta_batch_size: tasks sampled per family per meta-iteration.
      episodes_per_task: episodes rolled out per task for every inner step and again after adaptation.
      horizon: env steps per episode (at most the env's episode_length, 500 in Meta-World).

    Policy (`mjx_maml.policy`):
      hidden_sizes: widths of the policy's tanh hidden layers.
      context_size: CAVIA's context parameters (Zintgraf et al. 2019): with N > 0 the policy takes N
        extra inputs, a parameter vector initialised at 0, and the inner step adapts only them (SGD at
        `inner_lr`); every other parameter is learned by the outer step alone. 0: the inner step
        adapts every parameter (MAML).
      init_log_std: initial log of the policy's action std.
      output_init_scale: scale of the mean head's initial weights relative to flax's default
        (LeCun normal); small values start the action mean near 0 (1.0: flax's default).
      normalize_obs: standardise observations with running statistics of every iteration's
        pre-adaptation data, frozen within a meta-iteration and saved in the checkpoint.

    Inner step (adaptation, `mjx_maml.updates`):
      adapt_steps: inner updates; each rolls out fresh episodes with the current adapted policy and
        takes `ppo_epochs` full-batch steps on them.
      ppo_epochs: gradient steps per inner update.
      inner_lr: inner SGD step size (params - lr * grad); with `learn_inner_lr`, the initial value of
        every per-parameter step size.
      inner_step: "sgd" (fixed `inner_lr`) or "kl" (each step scaled so that KL(pi_before || pi_after)
        on the task's samples equals `inner_kl_target`).
      inner_kl_target: the KL (nats, mean over samples) of one "kl" inner step.
      inner_max_kl: "sgd": a cap on the KL(pi_before || pi_after) of each of an update's `ppo_epochs`
        steps (nats, mean over the task's samples): a step that would move the policy further is
        shortened to this KL, per task and step, in training and at meta-test (0: no cap). Unclipped,
        the meta-learned policy drifts to where one step at `inner_lr` moves it far (PAPER at 95
        iterations: KL 1.3 on average, 6.6 at the worst task) and overshoots (benchmarks/RESULTS.md §10).
      learn_inner_lr: meta-learn per-parameter inner step sizes (Meta-SGD; ProMP's trainable step
        size), updated by the outer step with theta.
      estimator: inner-loss estimator, one of lvc, naive, dice (see `losses`).
      first_order: drop the inner update's Jacobian from the meta-gradient (first-order MAML: the
        outer gradient is taken at phi as if phi did not depend on theta).
      inner_clip: PPO ratio clip of the inner surrogate, the ratio taken to the policy that sampled
        the task's data (0: unclipped, as ProMP's LVC objective and garage's MAML-TRPO). An inner
        update starts where that ratio is 1, so with `ppo_epochs` 1 the clip changes neither the
        update nor the meta-gradient at theta; it makes the adapted policy a clipped, kinked function
        of theta, which the outer step meets away from theta (TRPO's line search, the "ppo" step's
        later epochs): clipped at 0.1, TRPO's line search rejected ~6 of its tries every iteration for
        the KL bound and took ~1/4 of the step (benchmarks/RESULTS.md §11, "The inner clip").
      clip: PPO ratio clip of the "ppo" outer surrogate.

    Outer step (meta-update):
      outer_step: "ppo" (`outer_epochs` Adam steps at `outer_lr` on the clipped post-adaptation
        surrogate, stopped early once the KL between the adapted policies before and after the
        step exceeds `outer_kl_stop`) or "trpo" (one natural-gradient step within KL `outer_max_kl`:
        conjugate gradient with Hessian-vector products through the inner update, then a
        backtracking line search).
      outer_lr: Adam step size of the "ppo" outer step.
      outer_epochs: Adam steps per meta-iteration of the "ppo" outer step.
      outer_kl_stop: "ppo": no further epochs once the mean KL exceeds this (0: never stop early).
      outer_max_kl: "trpo": the step's KL bound (nats, mean over tasks and samples).
      cg_iters: "trpo": conjugate-gradient iterations.
      cg_damping: "trpo": damping added to the Fisher-vector products (F + damping I).
      line_search_steps: "trpo": backtracking steps tried before the step is rejected.
      line_search_ratio: "trpo": step shrink factor per backtracking step.

    Advantages (`mjx_maml.advantages`):
      gamma: discount.
      gae_lambda: GAE lambda (1.0: Monte-Carlo returns minus the baseline, as garage's MAML).
      baseline: per-task baseline: "linear" (garage/ProMP's feature regression, as published),
        "linear_std" (the same features standardised per column, ridge scaled to the data),
        "time" (time features only), "value" (a small MLP fitted per task and iteration).
      baseline_ridge: "linear_std" and "time": the ridge as a multiple of the fitted sample count
        (on standardised columns).
      baseline_holdout: fit the baseline of each episode on the task's other episodes (cross-fitting),
        so the advantages of an episode do not include its own overfit.
      success_bonus: reward added to every step at which the env reports success
        (`info["success"]`), in the returns that every advantage is computed from (the inner step,
        the outer step, meta-test's updates and the PPO baseline): Meta-World's success is a 5 cm
        radius (reach) where its shaped reward is already near its maximum. Reported returns stay
        the env's. 0: the env's reward alone.
    """

    meta_batch_size: int = 20
    episodes_per_task: int = 10
    horizon: int = 500
    hidden_sizes: tuple[int, ...] = (100, 100)
    context_size: int = 0
    init_log_std: float = -0.7
    output_init_scale: float = 0.01
    normalize_obs: bool = True
    adapt_steps: int = 1
    ppo_epochs: int = 1
    inner_lr: float = 0.1
    inner_step: InnerStep = "sgd"
    inner_kl_target: float = 0.01
    inner_max_kl: float = 0.0
    learn_inner_lr: bool = False
    estimator: Estimator = "lvc"
    first_order: bool = False
    inner_clip: float = 0.0
    clip: float = 0.1
    outer_step: OuterStep = "trpo"
    outer_lr: float = 0.01
    outer_epochs: int = 1
    outer_kl_stop: float = 0.0
    outer_max_kl: float = 0.01
    cg_iters: int = 10
    cg_damping: float = 1e-5
    line_search_steps: int = 15
    line_search_ratio: float = 0.8
    gamma: float = 0.99
    gae_lambda: float = 1.0
    baseline: Baseline = "linear_std"
    baseline_ridge: float = 0.1
    baseline_holdout: bool = False
    success_bonus: float = 0.0

    def __post_init__(self):
        for name in ("meta_batch_size", "episodes_per_task", "horizon", "adapt_steps", "ppo_epochs", "outer_epochs",
                     "cg_iters", "line_search_steps"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
                raise ValueError(f"{name} must be a positive integer; got {value!r}")
        if not self.hidden_sizes or any(not isinstance(w, int) or w <= 0 for w in self.hidden_sizes):
            raise ValueError(f"hidden_sizes must be a non-empty tuple of positive integers; got {self.hidden_sizes!r}")
        if not isinstance(self.context_size, int) or isinstance(self.context_size, bool) or self.context_size < 0:
            raise ValueError(f"context_size must be an integer >= 0 (0: adapt every parameter); got {self.context_size!r}")
        check_finite_fields(self)
        for name in ("inner_lr", "outer_lr", "clip", "output_init_scale", "inner_kl_target", "outer_max_kl", "baseline_ridge"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0; got {getattr(self, name)!r}")
        for name in ("inner_clip", "inner_max_kl", "outer_kl_stop", "cg_damping", "success_bonus"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0; got {getattr(self, name)!r}")
        if not 0.0 < self.line_search_ratio < 1.0:
            raise ValueError(f"line_search_ratio must be in (0, 1); got {self.line_search_ratio!r}")
        for name in ("gamma", "gae_lambda"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1]; got {getattr(self, name)!r}")
        for name, allowed in (("estimator", ESTIMATORS), ("baseline", BASELINES), ("inner_step", INNER_STEPS),
                              ("outer_step", OUTER_STEPS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"unknown {name} {getattr(self, name)!r}; allowed: {', '.join(allowed)}")
        if self.baseline_holdout and self.episodes_per_task < 2:
            raise ValueError(f"baseline_holdout needs episodes_per_task >= 2 (fits on the other episodes); got {self.episodes_per_task}")
        if self.inner_step == "kl" and self.inner_max_kl:
            raise ValueError(f"inner_max_kl {self.inner_max_kl} caps the 'sgd' inner step; inner_step 'kl' sizes each "
                             f"step to inner_kl_target ({self.inner_kl_target}) itself")
        if self.inner_step == "kl" and self.learn_inner_lr:
            raise ValueError("inner_step 'kl' sets the step size itself; it cannot be combined with learn_inner_lr")
        if self.context_size and (self.inner_step != "sgd" or self.learn_inner_lr):
            raise ValueError(f"context_size {self.context_size} (the inner step adapts the context only) needs inner_step "
                             f"'sgd' without learn_inner_lr; got inner_step {self.inner_step!r}, learn_inner_lr {self.learn_inner_lr}")

    def envs_per_family(self, n_devices: int) -> int:
        """Envs of each family in one device's batch env: its tasks per family times their episodes.

        Raises:
          ValueError: if the meta-batch does not split evenly over `n_devices`.
        """
        if self.meta_batch_size % n_devices:
            raise ValueError(
                f"meta_batch_size {self.meta_batch_size} does not divide over {n_devices} devices; "
                f"use a multiple of {n_devices} or fewer devices (--devices)"
            )
        return self.meta_batch_size // n_devices * self.episodes_per_task

    @property
    def env_rollouts(self) -> int:
        """Rollouts of the meta-batch per meta-iteration: one per inner step, one after adaptation."""
        return self.adapt_steps + 1


# The seed paper's Table I (Adam's one outer step is on the post-adaptation data; 5 adaptation steps at
# test: `evaluate --adapt-steps 5`); garage's linear baseline, raw observations, flax's initialisers.
PAPER_SETTINGS = dict(
    hidden_sizes=(100, 100), init_log_std=0.0, output_init_scale=1.0, normalize_obs=False, adapt_steps=1,
    ppo_epochs=3, inner_lr=0.01, inner_step="sgd", learn_inner_lr=False, estimator="lvc", first_order=False,
    inner_max_kl=0.0, inner_clip=0.1, clip=0.1, outer_step="ppo", outer_lr=0.01, outer_epochs=1, outer_kl_stop=0.0,
    baseline="linear", baseline_holdout=False, success_bonus=0.0,
)
_P, _H = PAPER_SETTINGS, PAPER_SETTINGS["hidden_sizes"]
# Named algorithm settings for `train --preset NAME`: (one-line description, MAMLConfig fields).
PRESETS: dict[str, tuple[str, dict]] = {
    "default": ("the configuration chosen by measurement (benchmarks/RESULTS.md §11)", {}),
    "paper": (f"the seed paper's Table I (PPO epochs {_P['ppo_epochs']}, clip {_P['clip']}, inner lr {_P['inner_lr']}, "
              f"outer Adam lr {_P['outer_lr']}, {len(_H)} x {_H[0]} network)", PAPER_SETTINGS),
    "large": ("the default with 10x its data per iteration (meta-batch 20 x 20 episodes per task): ML1:reach-v3 "
              "80 % after one step, 92 % after five, in 45 iterations (benchmarks/RESULTS.md §11)",
              {"meta_batch_size": 20, "episodes_per_task": 20}),
}
