"""Running observation statistics and the standardisation the policy applies with them.

The trainer updates the statistics once per meta-iteration from that iteration's pre-adaptation
observations (every task on every device) and uses them frozen for the next iteration's rollouts,
inner and outer steps; they travel in the checkpoint, so evaluation (and the PPO baseline trained
beside it) sees observations exactly as the trained policy did.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

# Added to the variance before its square root: a std floor of 1e-3 in observation units (1 mm for
# positions), so dimensions that barely move (e.g. a resting object's quaternion) are not blown up.
VARIANCE_FLOOR = 1e-6
# Standardised observations are clipped to +-CLIP (a dimension that was constant and starts moving
# cannot produce arbitrarily large inputs).
CLIP = 10.0


@struct.dataclass
class ObsStats:
    """Per-dimension mean and variance of `count` observations (count 0: the identity transform).

    Attributes:
      count: () float32 number of observations seen.
      mean: (O,) float32 mean.
      var: (O,) float32 population variance (1 while count is 0).
    """

    count: jax.Array
    mean: jax.Array
    var: jax.Array

    @classmethod
    def init(cls, size: int) -> ObsStats:
        return cls(jnp.zeros((), jnp.float32), jnp.zeros((size,), jnp.float32), jnp.ones((size,), jnp.float32))

    def normalize(self, obs: jax.Array) -> jax.Array:
        """(..., O) observations standardised and clipped to [-CLIP, CLIP]; unchanged while count is 0."""
        z = (obs - self.mean) * jax.lax.rsqrt(self.var + VARIANCE_FLOOR)
        return jnp.where(self.count > 0, jnp.clip(z, -CLIP, CLIP), obs)

    def update(self, obs: jax.Array, axis_name: str | None = None) -> ObsStats:
        """The statistics with the (..., O) batch `obs` merged in (Chan et al.'s parallel update);
        with `axis_name`, the batch is every device's `obs` on that mesh axis."""
        flat = obs.reshape(-1, obs.shape[-1]).astype(jnp.float32)
        n = jnp.asarray(flat.shape[0], jnp.float32)
        total, total_sq = flat.sum(0), jnp.square(flat).sum(0)
        if axis_name is not None:
            n, total, total_sq = jax.lax.psum((n, total, total_sq), axis_name)
        batch_mean = total / n
        batch_var = jnp.maximum(total_sq / n - jnp.square(batch_mean), 0.0)
        count = self.count + n
        delta = batch_mean - self.mean
        mean = self.mean + delta * n / count
        m2 = self.var * self.count + batch_var * n + jnp.square(delta) * self.count * n / count
        return ObsStats(count, mean, m2 / count)
