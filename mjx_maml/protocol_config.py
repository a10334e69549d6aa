"""The meta-test protocols' settings, validated on construction (their behaviour: `mjx_maml.protocols`).

A plain-Python module (no JAX import), so `python -m mjx_maml.evaluate` parses and validates its
options, and answers `--help`, before JAX starts. `mjx_maml.protocols.VariantsProtocol` and
`MetaWorldProtocol` extend these classes with the test-task plan and the summaries.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

from mjx_maml.validation import check_finite_fields

SPLITS = ("test", "train")  # a task set's splits the "variants" protocol draws from


@dataclasses.dataclass(frozen=True)
class VariantsSettings:
    """N unseen test variants per family, K fresh-data adaptation updates.

    Attributes:
      variants: N, variants per family.
      adapt_steps: K, fresh-data adaptation updates.
      split: the task set's split the variants (and families) come from: "test" (meta-test, the
        default) or "train" (the meta-training variants: what the meta-learner fits, against which
        the test split's numbers show the generalisation gap).
    """

    variants: int = 30
    adapt_steps: int = 5
    split: str = "test"

    name: ClassVar[str] = "variants"
    summary: ClassVar[str] = "N unseen test variants per family, K fresh-data updates, Wilson / Student-t intervals over variants"
    intervals: ClassVar[dict[str, str]] = {"success": "Wilson score over variants", "return": "Student t over variants"}

    def __post_init__(self):
        check_finite_fields(self)
        if not isinstance(self.variants, int) or self.variants <= 0:
            raise ValueError(f"variants (N) must be a positive integer; got {self.variants!r}")
        if not isinstance(self.adapt_steps, int) or self.adapt_steps < 0:
            raise ValueError(f"adapt_steps (K) must be an integer >= 0; got {self.adapt_steps!r}")
        if self.split not in SPLITS:
            raise ValueError(f"split must be one of {', '.join(map(repr, SPLITS))}; got {self.split!r}")

    @property
    def updates(self) -> int:
        return self.adapt_steps


@dataclasses.dataclass(frozen=True)
class MetaWorldSettings:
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

    name: ClassVar[str] = "metaworld"
    summary: ClassVar[str] = "Meta-World's metalearning_evaluation (10 rounds, 20 sub-envs, 1 update of 10 episodes)"
    intervals: ClassVar[dict[str, str]] = {"success": "Student t over evaluation rounds", "return": "Student t over evaluation rounds"}

    def __post_init__(self):
        check_finite_fields(self, "metaworld.")
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, int) or value <= 0:
                raise ValueError(f"metaworld.{f.name} must be a positive integer; got {value!r}")

    @property
    def updates(self) -> int:
        return self.adaptation_steps


# One line each, for --help.
PROTOCOL_SUMMARIES: dict[str, str] = {cls.name: cls.summary for cls in (VariantsSettings, MetaWorldSettings)}
