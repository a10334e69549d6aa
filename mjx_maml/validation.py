"""Finiteness checks shared by every config dataclass and by the training loop's metrics.

A plain-Python module (no JAX, no NumPy), so the command lines validate their settings before JAX
starts. A config's `__post_init__` calls `check_finite_fields(self, prefix)`; the training loop calls
`non_finite_items(record)` on the host copy of each iteration's metrics.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any


def _non_finite(value: Any) -> bool:
    """True for a float that is NaN or +-inf, or a tuple / list holding one."""
    if isinstance(value, (tuple, list)):
        return any(_non_finite(v) for v in value)
    return isinstance(value, float) and not math.isfinite(value)


def check_finite_fields(config: Any, prefix: str = "") -> None:
    """Rejects a NaN or infinite number in any field of the dataclass `config` (also inside tuples).

    Nested dataclass fields are left to their own `__post_init__`.

    Args:
      config: a dataclass instance.
      prefix: prepended to the field name in the message (e.g. "ppo." for `--ppo.lr`).

    Raises:
      ValueError: `<prefix><field> must be a finite number; got <value>` for the first such field.
    """
    for field in dataclasses.fields(config):
        value = getattr(config, field.name)
        if _non_finite(value):
            raise ValueError(f"{prefix}{field.name} must be a finite number; got {value!r}")


def non_finite_items(record: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """The (key, value) pairs of `record` whose value is a non-finite float (or holds one), in order."""
    return [(key, value) for key, value in record.items() if _non_finite(value)]
