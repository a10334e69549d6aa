"""The batch layout every batched stage shares: family-major, E consecutive episodes per task.

A batch over F families holds K tasks of family 0, then K of family 1, ...; an env batch repeats each
task E times consecutively (its E episodes). A batch split over D devices is laid out as D blocks,
each family-major with K / D tasks per family. Every function here acts on pytrees whose leaves
share the leading batch axis.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeVar

import jax
import jax.numpy as jnp
import numpy as np

T = TypeVar("T")


def concat_families(batches: Sequence[T]) -> T:
    """One family-major batch from per-family batches (leading axes K_0, K_1, ... -> sum K_f)."""
    return jax.tree.map(lambda *xs: jnp.concatenate(xs), *batches)


def repeat_episodes(tasks: T, episodes: int) -> T:
    """(N, ...) tasks -> (N * E, ...) env tasks: each task repeated E = `episodes` times consecutively."""
    return jax.tree.map(lambda x: jnp.repeat(x, episodes, axis=0), tasks)


def family_groups(tree: T, group_size: int) -> list[T]:
    """A family-major batch (F * G, ...) split into its F per-family slices (G, ...)."""
    n = jax.tree.leaves(tree)[0].shape[0]
    if n % group_size:
        raise ValueError(f"a batch of {n} does not split into groups of {group_size}")
    return [jax.tree.map(lambda x, i=i: x[i * group_size : (i + 1) * group_size], tree) for i in range(n // group_size)]


def device_major(tree: T, n_families: int, n_devices: int) -> T:
    """(F * K, ...) family-major -> (D * F * K/D, ...): D device blocks, each family-major."""

    def blocks(x):
        x = x.reshape((n_families, n_devices, -1) + x.shape[1:])
        return jnp.swapaxes(x, 0, 1).reshape((-1,) + x.shape[3:])

    return jax.tree.map(blocks, tree)


def pick_variants(pool: T, n_families: int, index: np.ndarray) -> T:
    """(F * N, ...) picked from a family-major pool of P variants per family by (F, N) per-family indices."""
    per_family = jax.tree.leaves(pool)[0].shape[0] // n_families
    flat = (np.arange(n_families)[:, None] * per_family + np.asarray(index)).reshape(-1)
    return jax.tree.map(lambda x: x[flat], pool)
