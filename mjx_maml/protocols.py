"""Meta-test protocols: which test tasks an evaluation adapts on, and how its results are summarised.

A protocol object has a `name`, `updates` (K, the adaptation updates it needs), `intervals` (how its
95 % intervals are computed), `plan(task_set, seed, episodes, horizon, run_config) -> Plan` (episodes
and horizon 0: the protocol's defaults, which may be the run's own) and
`summarise(curve, step, families) -> {"success" | "return": {family | "all": Estimate}}`.
Each protocol extends its settings dataclass (`mjx_maml.protocol_config`: fields, validation, `updates`,
`name`, `summary`, `intervals`), which the command line parses before JAX starts.

- `VariantsProtocol` ("variants"): N test variants per family (`TaskSet.sample(rng, "test", N)`;
  with `split="train"` the meta-training families' variants instead), K updates. Success of a variant = success at any step of its deterministic episode; rates get
  Wilson intervals over the N variants, returns Student-t intervals over them.
- `MetaWorldProtocol` ("metaworld"): Meta-World's `metalearning_evaluation` (metaworld/evaluation.py,
  v3.1): the test classes' first `total_tasks_per_cls` (40) goals are dealt over `meta_batch_size`
  (20) sub-envs (`tasks[j::S]`, S = 20 / families, each sub-env cycling through its reshuffled share,
  as its pseudo-random task wrapper does); for each of `num_evals` (10) rounds every sub-env adapts
  from theta with `adaptation_steps` (1) updates of `adaptation_episodes` (10) full 500-step episodes,
  then `evaluation()` counts the first `evaluation_episodes` (3) deterministic episodes of each family
  to end under terminate-on-success (`stats.metaworld_counted_episodes`); returns are up to the
  success step. A family's result is the mean over rounds (Student-t interval over the rounds), the
  "all" row Meta-World's mean over families, per round.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import numpy as np

from envs import layout
from mjx_maml import stats
from mjx_maml.adaptation import Curve
from mjx_maml.protocol_config import MetaWorldSettings, VariantsSettings

Summary = dict[str, dict[str, stats.Estimate]]


@dataclasses.dataclass(frozen=True)
class Plan:
    """What a protocol runs: N variants per family of `families` (tasks family-major), K updates of E x H steps,
    each count of updates scored by one deterministic episode of `test_horizon` steps (0: H)."""

    families: tuple[str, ...]
    tasks: Any
    per_family: int
    updates: int
    episodes: int
    horizon: int
    test_horizon: int = 0

    def first_variants(self, n_families: int, n: int) -> Plan:
        """The plan restricted to the first `n` variants of every family (tasks stay family-major).

        Raises:
          ValueError: if `n` exceeds the plan's variants per family.
        """
        if n > self.per_family:
            raise ValueError(f"ppo.variants {n} exceeds the {self.per_family} variants per family being evaluated")
        index = np.tile(np.arange(n), (n_families, 1))
        return dataclasses.replace(self, tasks=layout.pick_variants(self.tasks, n_families, index), per_family=n)


class VariantsProtocol(VariantsSettings):
    """N unseen test variants per family, K fresh-data adaptation updates (settings: `VariantsSettings`)."""

    def plan(self, task_set: Any, seed: int, episodes: int, horizon: int, run_config: Any) -> Plan:
        """`variants` tasks per family of the `split`; episodes and horizon default (0) to the run's."""
        tasks = task_set.sample(jax.random.PRNGKey(seed), self.split, self.variants)
        families = task_set.train_families if self.split == "train" else task_set.test_families
        return Plan(tuple(families), tasks, self.variants, self.adapt_steps, episodes or run_config.episodes_per_task,
                    horizon or run_config.horizon)

    def summarise(self, curve: Curve, step: int, families: tuple[str, ...]) -> Summary:
        row = curve.eval_steps.index(step)
        success = np.asarray(curve.eval_success[row]).reshape(len(families), -1)
        ret = np.asarray(curve.eval_return[row]).reshape(len(families), -1)
        out = {"success": {f: stats.rate_estimate(success[i]) for i, f in enumerate(families)},
               "return": {f: stats.mean_estimate(ret[i]) for i, f in enumerate(families)}}
        out["success"]["all"], out["return"]["all"] = stats.rate_estimate(success), stats.mean_estimate(ret)
        return out


class MetaWorldProtocol(MetaWorldSettings):
    """Meta-World's meta-learning evaluation (settings and defaults: `MetaWorldSettings`)."""

    def plan(self, task_set: Any, seed: int, episodes: int, horizon: int, run_config: Any) -> Plan:
        """Meta-World's dealing of test goals, `adaptation_episodes` per update (`episodes` is not
        used); the horizon defaults (0) to the protocol's."""
        del episodes, run_config
        families = tuple(task_set.test_families)
        pool = task_set.test_tasks
        pool_size = jax.tree.leaves(pool)[0].shape[0] // len(families)
        index = metaworld_indices(np.random.default_rng(seed), len(families), self, pool_size)
        return Plan(families, layout.pick_variants(pool, len(families), index), index.shape[1], self.adaptation_steps,
                    self.adaptation_episodes, horizon or self.horizon)

    def summarise(self, curve: Curve, step: int, families: tuple[str, ...]) -> Summary:
        row = curve.eval_steps.index(step)
        n_families, rounds = len(families), self.num_evals
        shape = (n_families, rounds, -1)
        success = np.asarray(curve.eval_success[row]).reshape(shape)
        length = np.asarray(curve.eval_length[row]).reshape(shape)
        ret = np.asarray(curve.eval_return_to_success[row]).reshape(shape)
        round_success, round_return = np.empty((n_families, rounds)), np.empty((n_families, rounds))
        for i in range(n_families):
            for r in range(rounds):
                sub_env, _ = stats.metaworld_counted_episodes(length[i, r], self.evaluation_episodes)
                round_success[i, r], round_return[i, r] = success[i, r, sub_env].mean(), ret[i, r, sub_env].mean()
        out = {"success": {f: stats.mean_estimate(round_success[i]) for i, f in enumerate(families)},
               "return": {f: stats.mean_estimate(round_return[i]) for i, f in enumerate(families)}}
        out["success"]["all"] = stats.mean_estimate(round_success.mean(0))
        out["return"]["all"] = stats.mean_estimate(round_return.mean(0))
        return out


def metaworld_indices(rng: np.random.Generator, n_families: int, protocol: MetaWorldSettings, pool_size: int) -> np.ndarray:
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


PROTOCOLS: dict[str, type] = {p.name: p for p in (VariantsProtocol, MetaWorldProtocol)}
