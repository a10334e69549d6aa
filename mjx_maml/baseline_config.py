"""The PPO-from-scratch baseline's settings (`PPOConfig`), validated on construction.

A plain-Python module (no JAX import), so `python -m mjx_maml.evaluate` parses and validates its
options, and answers `--help`, before JAX starts; `mjx_maml.baseline` re-exports it.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

from mjx_maml.validation import check_finite_fields

Optimizer = Literal["adam", "sgd"]
# One line each, for --help.
OPTIMIZERS: dict[str, str] = {
    "adam": "Adam at --ppo.lr, as PPO is run from scratch (Schulman et al. 2017; garage's and the paper's baselines)",
    "sgd": "plain SGD at --ppo.lr (params - lr * grad): MAML's inner update applied to random params",
}


@dataclasses.dataclass(frozen=True)
class PPOConfig:
    """The from-scratch PPO baseline.

    Attributes:
      steps: update counts to report (the table's "PPO <s> steps" rows); max(steps) updates are run.
      optimizer: "adam" (Adam, as PPO is run from scratch) or "sgd" (MAML's inner SGD step).
      lr: the optimiser's step size.
      epochs: full-batch optimiser steps on each update's data (PPO's epochs; the paper's 3).
      clip: PPO's clip range of the surrogate (the paper's 0.1).
      variants: variants per family trained (the first ones of the evaluated set; 0: all of them).
        PPO's 500 sequential updates cost ~100x MAML's adaptation, so on a CPU fewer variants keep
        the baseline affordable (its intervals widen accordingly).
      chunk: updates per compiled call (0: all U in one call). With C > 0 the baseline saves its
        state after every C updates (`ppo_progress.npz` in the output dir), so an evaluation under
        --time-budget stops between chunks and `--resume` continues it bit for bit: 500 updates of
        paper-scale episodes outlast one 10-minute GPU call. Chunked and unchunked runs may differ
        in the last float bits (XLA compiles the two scans apart).
    """

    steps: tuple[int, ...] = (5, 500)
    optimizer: Optimizer = "adam"
    lr: float = 3e-4
    epochs: int = 3
    clip: float = 0.1
    variants: int = 0
    chunk: int = 0

    def __post_init__(self):
        check_finite_fields(self, "ppo.")
        if not self.steps or any(not isinstance(s, int) or s < 0 for s in self.steps):
            raise ValueError(f"ppo.steps must be a non-empty tuple of integers >= 0; got {self.steps!r}")
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"unknown ppo.optimizer {self.optimizer!r}; allowed: {', '.join(OPTIMIZERS)}")
        if not self.lr > 0:
            raise ValueError(f"ppo.lr must be > 0; got {self.lr!r}")
        if not isinstance(self.epochs, int) or self.epochs < 1:
            raise ValueError(f"ppo.epochs must be an integer >= 1; got {self.epochs!r}")
        if not 0 < self.clip < 1:
            raise ValueError(f"ppo.clip must be in (0, 1); got {self.clip!r}")
        if not isinstance(self.variants, int) or self.variants < 0:
            raise ValueError(f"ppo.variants must be >= 0 (0: all); got {self.variants!r}")
        if not isinstance(self.chunk, int) or self.chunk < 0:
            raise ValueError(f"ppo.chunk must be an integer >= 0 (0: one call); got {self.chunk!r}")

    @property
    def n_updates(self) -> int:
        return max(self.steps)
