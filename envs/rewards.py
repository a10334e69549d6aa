"""Meta-World's reward utilities (docs/metaworld.md §1.8) as pure jnp functions.

All positions are world-frame metres; every function works on unbatched values and `vmap`s.
"""

from __future__ import annotations

import math

import jax.numpy as jnp

_LONG_TAIL_SCALE = math.sqrt(1.0 / 0.1 - 1.0)  # = 3: value 0.1 at one margin outside the bounds
_GAUSSIAN_SCALE = math.sqrt(-2.0 * math.log(0.1))


def tolerance(x, bounds: tuple[float, float], margin, sigmoid: str = "long_tail"):
    """1 inside `bounds`, decaying with distance outside (0.1 at one `margin` away).

    Args:
      x: () value.
      bounds: (lo, hi) with lo <= hi.
      margin: () >= 0; with 0, the result is 0 outside the bounds.
      sigmoid: "long_tail" (1 / (1 + 9 d^2)) or "gaussian" (0.1 ** (d^2)).
    """
    lo, hi = bounds
    in_bounds = (lo <= x) & (x <= hi)
    safe_margin = jnp.where(margin > 0, margin, 1.0)
    d = jnp.where(x < lo, lo - x, x - hi) / safe_margin
    if sigmoid == "long_tail":
        value = 1.0 / ((d * _LONG_TAIL_SCALE) ** 2 + 1.0)
    elif sigmoid == "gaussian":
        value = jnp.exp(-0.5 * (d * _GAUSSIAN_SCALE) ** 2)
    else:
        raise ValueError(f"unknown sigmoid {sigmoid!r}; allowed: 'long_tail', 'gaussian'")
    outside = jnp.where(margin > 0, value, 0.0)
    return jnp.where(in_bounds, 1.0, outside)


def hamacher_product(a, b):
    """a*b / (a + b - a*b), 0 where the denominator is 0; a, b in [0, 1]."""
    denominator = a + b - a * b
    safe = jnp.where(denominator > 0, denominator, 1.0)
    return jnp.where(denominator > 0, a * b / safe, 0.0)


def rect_prism_tolerance(curr, zero, one):
    """Product of per-axis fractions (curr - zero) / (one - zero) inside the box, else 1 (docs/metaworld.md §1.8)."""
    lo, hi = jnp.minimum(zero, one), jnp.maximum(zero, one)
    inside = jnp.all((lo <= curr) & (curr <= hi))
    return jnp.where(inside, jnp.prod((curr - zero) / (one - zero)), 1.0)


def gripper_caging(
    action,
    obj,
    obj_init,
    tcp,
    init_tcp,
    left_pad,
    right_pad,
    *,
    obj_radius: float,
    pad_success_thresh: float,
    object_reach_radius: float,
    xz_thresh: float,
    desired_gripper_effort: float = 1.0,
    medium_density: bool = False,
    low_density: bool = False,
):
    """`SawyerXYZEnv._gripper_caging_reward`, the base version (push, handle-pull, peg, coffee-push).

    Args:
      action: (4,) the step's action (a[3] is the gripper effort).
      obj, obj_init, tcp, init_tcp, left_pad, right_pad: (3,) positions.
    Returns:
      () caging-and-gripping reward in [0, 1]: high density (averaged with the caging term) unless
      `medium_density` (averaged with a reach term) or `low_density` (neither, as shelf-place's
      `high_density=False` call).
    """
    caging_lr = [
        tolerance(
            jnp.abs(pad[1] - obj[1]),
            (obj_radius, pad_success_thresh),
            jnp.abs(jnp.abs(pad[1] - obj_init[1]) - pad_success_thresh),
        )
        for pad in (left_pad, right_pad)
    ]
    caging_y = hamacher_product(*caging_lr)
    xz = jnp.array([0, 2])
    caging_xz_margin = jnp.linalg.norm(obj_init[xz] - init_tcp[xz]) - xz_thresh
    caging_xz = tolerance(jnp.linalg.norm(tcp[xz] - obj[xz]), (0.0, xz_thresh), caging_xz_margin)
    gripper_closed = jnp.minimum(jnp.maximum(0.0, action[3]), desired_gripper_effort) / desired_gripper_effort
    caging = hamacher_product(caging_y, caging_xz)
    gripping = jnp.where(caging > 0.97, gripper_closed, 0.0)
    caging_and_gripping = hamacher_product(caging, gripping)
    if medium_density:
        tcp_to_obj_init = jnp.linalg.norm(obj_init - init_tcp)
        reach = tolerance(
            jnp.linalg.norm(obj - tcp),
            (0.0, object_reach_radius),
            jnp.abs(tcp_to_obj_init - object_reach_radius),
        )
        return (caging_and_gripping + reach) / 2.0
    if low_density:
        return caging_and_gripping
    return (caging_and_gripping + caging) / 2.0


def _signed_pad_caging(obj, left_pad, right_pad, lo: float, hi: float):
    """Variant A/B pad terms: signed pad offsets, margins from the *current* pads (live views)."""
    right_offset = obj[1] - right_pad[1]
    left_offset = left_pad[1] - obj[1]
    right_margin = jnp.abs(jnp.abs(obj[1] - right_pad[1]) - 0.05)
    left_margin = jnp.abs(jnp.abs(obj[1] - left_pad[1]) - 0.05)
    right = tolerance(right_offset, (lo, hi), right_margin)
    left = tolerance(left_offset, (lo, hi), left_margin)
    return hamacher_product(left, right)


def _xz_caging(obj, obj_init, tcp, init_tcp, xz_thresh: float):
    xz = jnp.array([0, 2])
    margin = jnp.linalg.norm(obj_init[xz] - init_tcp[xz]) - xz_thresh
    return tolerance(jnp.linalg.norm(tcp[xz] - obj[xz]), (0.0, xz_thresh), margin)


def gripper_caging_sweep(obj, obj_init, tcp, init_tcp, left_pad, right_pad, *, obj_radius: float, grip_band: float, xz_thresh: float):
    """Caging variant B (sweep, sweep-into, push-back): the action is not used. Returns () in [0, 1]."""
    y_caging = _signed_pad_caging(obj, left_pad, right_pad, obj_radius, 0.05)
    y_gripping = _signed_pad_caging(obj, left_pad, right_pad, obj_radius, obj_radius + grip_band)
    caging = hamacher_product(y_caging, _xz_caging(obj, obj_init, tcp, init_tcp, xz_thresh))
    gripping = jnp.where(caging > 0.95, y_gripping, 0.0)
    return (caging + gripping) / 2.0


def gripper_caging_pick(action, obj, obj_init, tcp, init_tcp, left_pad, right_pad):
    """Caging variant A (pick-place). Returns () in [0, 1]."""
    y_caging = _signed_pad_caging(obj, left_pad, right_pad, 0.015, 0.05)
    caging = hamacher_product(y_caging, _xz_caging(obj, obj_init, tcp, init_tcp, 0.005))
    closed = jnp.clip(action[3], 0.0, 1.0)
    gripping = jnp.where(caging > 0.97, closed, 0.0)
    return (hamacher_product(caging, gripping) + caging) / 2.0


def reach(tcp, target, hand_init_pos, radius: float = 0.05):
    """reach-v3's (and reach-wall-v3's) reward and success: 10 x `tolerance` of the tool-centre point's
    distance (m) to `target` within `radius`, margin the distance from `hand_init_pos`; success within
    `radius`. Returns (reward in [0, 10], success in {0, 1})."""
    distance = jnp.linalg.norm(tcp - target)
    reward = 10.0 * tolerance(distance, (0.0, radius), jnp.linalg.norm(hand_init_pos - target))
    return reward, (distance <= radius).astype(jnp.float32)
