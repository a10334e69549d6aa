"""Host-side statistics of evaluation results: 95 % confidence intervals, Meta-World's episode counting
and the moving average of learning curves. Plain NumPy / SciPy on small arrays.

Intervals (two-sided, 95 %):
- success rates of N independent Bernoulli outcomes (one per task variant): the Wilson score interval,
  which stays inside [0, 1] and keeps its coverage at rates of 0 or 1 and small N, where the normal
  approximation collapses to a zero-width interval;
- means of real values (returns, or per-round success rates of Meta-World's protocol): Student's t
  interval mean +- t_{0.975, n-1} s / sqrt(n) with the sample std s (ddof 1); undefined (NaN bounds)
  for n = 1.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import stats as scipy_stats

CONFIDENCE = 0.95
Z_95 = float(scipy_stats.norm.ppf(0.5 + CONFIDENCE / 2))  # 1.95996...


@dataclasses.dataclass(frozen=True)
class Estimate:
    """A mean with its 95 % interval [lo, hi] over n samples, and the interval's method."""

    mean: float
    lo: float
    hi: float
    n: int
    method: str

    def to_json(self) -> dict:
        """JSON-ready dict; NaN bounds (undefined intervals) become None."""
        clean = lambda x: None if math.isnan(x) else x  # noqa: E731
        return {"mean": self.mean, "lo": clean(self.lo), "hi": clean(self.hi), "n": self.n, "method": self.method}


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial rate: `successes` out of `n` trials (n >= 1)."""
    if n < 1 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n and n >= 1; got successes={successes}, n={n}")
    p = successes / n
    denom = 1.0 + z**2 / n
    centre = (p + z**2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z**2 / (4 * n**2)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def rate_estimate(outcomes: np.ndarray) -> Estimate:
    """Success rate of (n,) outcomes in {0, 1} with its Wilson interval."""
    outcomes = np.asarray(outcomes, np.float64).reshape(-1)
    if outcomes.size == 0 or not np.all((outcomes == 0) | (outcomes == 1)):
        raise ValueError(f"outcomes must be a non-empty array of 0/1 values; got {outcomes!r}")
    k, n = int(outcomes.sum()), outcomes.size
    lo, hi = wilson_interval(k, n)
    return Estimate(k / n, lo, hi, n, "wilson")


def mean_estimate(values: np.ndarray) -> Estimate:
    """Mean of (n,) real values with its Student-t interval (NaN bounds if n == 1)."""
    values = np.asarray(values, np.float64).reshape(-1)
    if values.size == 0 or not np.all(np.isfinite(values)):
        raise ValueError(f"values must be a non-empty array of finite numbers; got {values!r}")
    n, mean = values.size, float(values.mean())
    if n == 1:
        return Estimate(mean, math.nan, math.nan, 1, "student-t")
    half = float(scipy_stats.t.ppf(0.5 + CONFIDENCE / 2, n - 1)) * float(values.std(ddof=1)) / math.sqrt(n)
    return Estimate(mean, mean - half, mean + half, n, "student-t")


def metaworld_counted_episodes(length: np.ndarray, num_episodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Which sub-envs' episodes Meta-World's `evaluation()` counts for one task family.

    Meta-World steps the family's S sub-envs in lockstep with same-step auto-reset and terminate-on-
    success, and keeps the first `num_episodes` episodes of the family to end (ties: lower sub-env
    index first). With a deterministic policy and reset, sub-env j repeats one episode of `length[j]`
    steps (first success step, or the horizon), so its m-th episode ends at step m * length[j].

    Args:
      length: (S,) episode length of each sub-env in steps, >= 1.
      num_episodes: episodes counted (Meta-World's `evaluation_episodes`, 3 in its protocol).

    Returns:
      (sub_env (num_episodes,) index of each counted episode, end_step (num_episodes,)), in order.
    """
    length = np.asarray(length, np.int64)
    ends = [(m * int(length[j]), j) for j in range(length.size) for m in range(1, num_episodes + 1)]
    ends.sort()
    counted = ends[:num_episodes]
    return np.array([j for _, j in counted]), np.array([t for t, _ in counted])


def moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over the last `window` points (fewer at the start); same length as (n,) x."""
    if window < 1:
        raise ValueError(f"window must be >= 1; got {window}")
    x = np.asarray(x, np.float64)
    csum = np.concatenate([[0.0], np.cumsum(x)])
    idx = np.arange(1, x.size + 1)
    start = np.maximum(idx - window, 0)
    return (csum[idx] - csum[start]) / (idx - start)
