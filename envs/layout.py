"""The batch layout every batch of envs, tasks and per-task data shares: family-major, E episodes per task.

A batch over F task families holds each family's entries consecutively, in the families' order
(family-major): K tasks per family give (F * K, ...) leaves, family f at rows [f * K, (f + 1) * K).
Rolled out for E episodes each, every task is repeated E times consecutively: (F * K * E, ...), task i
at rows [i * E, (i + 1) * E), which is also family-major with K * E envs per family
(`envs.VectorEnv(families, K * E)`). Split over D devices, each device holds K / D tasks of every
family, itself family-major (`device_major`).

Every function takes pytrees (e.g. a `Task` batch, a `State`, per-task PRNG keys) whose leaves all
carry the batch axis first, works on the host and inside `jit` alike, and is the one place that layout
is derived.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, TypeVar

import jax
import jax.numpy as jnp
import numpy as np

T = TypeVar("T")


def _batch_size(tree: Any) -> int:
    leaves = jax.tree.leaves(tree)
    if not leaves:
        raise ValueError("the batch has no array leaves")
    return leaves[0].shape[0]


def _groups_of(tree: Any, n_groups: int, what: str) -> int:
    """The size of each of `n_groups` equal groups of the batch; a ValueError if they do not divide it."""
    size = _batch_size(tree)
    if n_groups < 1 or size % n_groups:
        raise ValueError(f"a batch of {size} does not split into {n_groups} {what}")
    return size // n_groups


def concat_families(batches: Sequence[T]) -> T:
    """One family-major batch from per-family batches, in the given order.

    Args:
      batches: F pytrees of the same structure, family f's leaves (K_f, ...).
    Returns:
      The pytree with leaves (sum_f K_f, ...): family 0's rows first, then family 1's, ...
    """
    if not batches:
        raise ValueError("concat_families needs at least one batch")
    return jax.tree.map(lambda *xs: jnp.concatenate(xs), *batches)


def repeat_episodes(tasks: T, episodes: int) -> T:
    """Each task repeated `episodes` times consecutively: the env batch of E episodes per task.

    Args:
      tasks: pytree with leaves (N, ...), N tasks (family-major).
      episodes: E >= 1.
    Returns:
      The pytree with leaves (N * E, ...): rows [i * E, (i + 1) * E) are task i.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1; got {episodes}")
    return jax.tree.map(lambda x: jnp.repeat(x, episodes, axis=0), tasks)


def family_groups(tree: T, group_size: int) -> list[T]:
    """The per-family slices of a family-major batch.

    Args:
      tree: pytree with leaves (F * G, ...).
      group_size: G, the entries per family.
    Returns:
      F pytrees with leaves (G, ...), family f's rows [f * G, (f + 1) * G).
    """
    if group_size < 1:
        raise ValueError(f"group_size must be >= 1; got {group_size}")
    size = _batch_size(tree)
    if size % group_size:
        raise ValueError(f"a batch of {size} does not split into groups of {group_size}")
    return [jax.tree.map(lambda x, i=i: x[i * group_size : (i + 1) * group_size], tree) for i in range(size // group_size)]


def device_major(tree: T, n_families: int, n_devices: int) -> T:
    """A family-major batch reordered into D device blocks, each family-major over its share.

    Device d gets tasks [d * K / D, (d + 1) * K / D) of every family, so sharding the result's leading
    axis over D devices gives each device a family-major batch of F * K / D tasks.

    Args:
      tree: pytree with leaves (F * K, ...), family-major with K tasks per family.
      n_families: F.
      n_devices: D; must divide K.
    Returns:
      The pytree with leaves (D * F * (K / D), ...): device block d (rows [d * F * K / D, (d + 1) * F * K / D))
      holds family 0's share, then family 1's, ...
    """
    per_family = _groups_of(tree, n_families, "families")
    if n_devices < 1 or per_family % n_devices:
        raise ValueError(f"{per_family} tasks per family do not split over {n_devices} devices")
    local = per_family // n_devices

    def reorder(x):
        x = x.reshape((n_families, n_devices, local) + x.shape[1:])
        return jnp.swapaxes(x, 0, 1).reshape((-1,) + x.shape[3:])

    return jax.tree.map(reorder, tree)


def pick_variants(pool: T, n_families: int, index: np.ndarray | jax.Array) -> T:
    """Picks per-family variants from a family-major pool.

    Args:
      pool: pytree with leaves (F * P, ...), family-major with P variants per family.
      n_families: F.
      index: (F, N) int, row f the indices (in [0, P)) of family f's picks.
    Returns:
      The pytree with leaves (F * N, ...), family-major: rows [f * N, (f + 1) * N) are family f's
      variants index[f].
    """
    per_family = _groups_of(pool, n_families, "families")
    if np.ndim(index) != 2 or np.shape(index)[0] != n_families:
        raise ValueError(f"index must have shape ({n_families}, N); got {np.shape(index)}")
    flat = (np.arange(n_families)[:, None] * per_family + index).reshape(-1)
    return jax.tree.map(lambda x: x[flat], pool)
