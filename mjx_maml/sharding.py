"""The device mesh the meta-batch is split over: one 1-D axis, "batch", over every device JAX sees.

Algorithms shard their per-task work over `BATCH_AXIS` with `jax.shard_map` (see
`mjx_maml.agents.maml`); the mesh may span several hosts (`jax.distributed`).
"""

from __future__ import annotations

import jax
import numpy as np
from jax.sharding import Mesh

BATCH_AXIS = "batch"


def device_mesh(n_devices: int | None = None) -> Mesh:
    """A 1-D mesh over the first `n_devices` of `jax.devices()` (all of them, every host's, by default)."""
    devices = jax.devices()
    n = len(devices) if n_devices is None else n_devices
    if not 1 <= n <= len(devices):
        raise ValueError(f"n_devices must be in [1, {len(devices)}] (the devices JAX sees); got {n_devices}")
    return Mesh(np.asarray(devices[:n]), (BATCH_AXIS,))
