"""The wrench (a ring nut on a handle) and the peg of `sawyer_assembly_peg.xml` (assembly; disassemble's scene too).

The wrench is a free body (`RoundNut`, turned 90 deg about z) whose ring is Meta-World's octagon of eight
capsules (r 1.9 cm) around a 9.6 cm circle, with a handle (a box, where the fingers grip, and a cylinder
joining it to the ring). The peg (`peg`, placed per task) is a vertical cylinder r 2 cm, 10 cm tall. Here
the peg is a capsule of that radius whose caps end at the cylinder's ends (its sides are exact over its
middle 6 cm; MJX has no capsule-cylinder collision but an iterative SDF search), and the handle's
cylinder is visual (measured: the pads and claws touch only the handle's box). The ring collides with the
table and the peg; the fingers with the handle's box.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from envs import scene
from envs.sawyer import SawyerEnv, recorded_body_point

HANDLE_HALF_LENGTH = 0.01  # WRENCH_HANDLE_LENGTH / 2: the grasp point follows the hand in x within this
UPRIGHT_QUAT = (0.707, 0.0, 0.0, 0.707)  # `_reward_quat`'s ideal wrench (w, x, y, z): turned 90 deg about z
QUAT_TOLERANCE = 0.4  # 1 - |quat - ideal| / 0.4, floored at 0: multiplies the reward
PEG_HALF_HEIGHT, PEG_RADIUS = 0.05, 0.02

# Meta-World's `asmbly_col` class: condim 3, solref (0.01, 1), solimp (0.99, 0.99, 0.01), default friction.
_COL = scene.object_contact()
# The ring's capsules as in assembly_peg.xml: (position, euler).
_RING = (
    ("0.048 0 0", "1.57 0 0"), ("0 0.048 0", "0 1.57 0"), ("0.036 0.036 0", "1.57 0.785 0.785"),
    ("-0.048 0 0", "1.57 0 0"), ("0 -0.048 0", "0 1.57 0"), ("-0.036 0.036 0", "1.57 -0.785 -0.785"),
    ("-0.036 -0.036 0", "1.57 0.785 0.785"), ("0.036 -0.036 0", "1.57 -0.785 -0.785"),
)
RING_GEOMS = tuple(f"ring{i}" for i in range(len(_RING)))
_ring = "\n".join(
    f'        <geom name="{name}" type="capsule" pos="{pos}" euler="{euler}" size="0.019 0.015" rgba=".7 .7 .7 1" {_COL}/>'
    for name, (pos, euler) in zip(RING_GEOMS, _RING)
)
WRENCH_BODIES = f"""
    <body name="RoundNut" pos="0.1 0.6 0.02" quat="0.707106781 0 0 0.707106781">
      <freejoint name="nutjoint"/>
      <body name="asmbly_peg">
        <inertial pos="0 -0.0327272727 0" quat="0.499999854 0.49998572 -0.500000145 0.50001428" mass="0.22"
                  diaginertia="0.00113054938 0.000917907109 0.000247144551"/>
{_ring}
        <geom name="WrenchHandle" type="box" pos="0 -0.13 0" size="0.019 0.038 0.016" rgba=".2 .6 .2 1" {_COL}/>
        <geom type="cylinder" euler="1.57 0 0" pos="0 -0.1 0" size="0.012 0.05" rgba=".7 .7 .7 1" contype="0" conaffinity="0"/>
        <site name="RoundNut" pos="0 0 0" size="0.002" rgba="1 0 0 1"/>
        <site name="RoundNut-8" pos="0 -0.13 0" size="0.005" rgba="1 1 1 1"/>
      </body>
    </body>
    <body name="peg" pos="0.1 0.8 0.05">
      <geom name="peg" type="capsule" size="{PEG_RADIUS} {PEG_HALF_HEIGHT - PEG_RADIUS:g}" rgba="1 0.3 0.3 1"
            friction="1 0.005 0.0001" contype="0" conaffinity="0"/>
      <site name="pegTop" pos="0 0 {PEG_HALF_HEIGHT}" size="0.005" rgba="0 0.8 0 1"/>
    </body>
"""
WRENCH_PAIRS = (
    tuple(("table_top", g) for g in RING_GEOMS)
    + tuple(("peg", g) for g in RING_GEOMS)
    + scene.finger_pairs("WrenchHandle")
)


def grasp_point(hand: jax.Array, wrench: jax.Array) -> jax.Array:
    """The caging's wrench point (3,): the handle site with its x replaced by the hand's while within
    HANDLE_HALF_LENGTH of it (Meta-World's `wrench_threshed`)."""
    return wrench.at[0].set(jnp.where(jnp.abs(wrench[0] - hand[0]) < HANDLE_HALF_LENGTH, hand[0], wrench[0]))


def upright(quat: jax.Array) -> jax.Array:
    """`_reward_quat`: 1 - |quat - UPRIGHT_QUAT| / QUAT_TOLERANCE, floored at 0 (quat (4,), w x y z)."""
    return jnp.maximum(1.0 - jnp.linalg.norm(quat - jnp.array(UPRIGHT_QUAT)) / QUAT_TOLERANCE, 0.0)


class WrenchEnv(SawyerEnv):
    """Scene and observation of the wrench families: obs[4:7] the handle (site `RoundNut-8`), obs[7:11] the
    `RoundNut` body's xquat (w, x, y, z); the rewards also read the ring's centre (site `RoundNut`, `live_extra`)."""

    min_object_goal_xy = 0.1  # Meta-World redraws while rand[0:2] and rand[3:5] are within 10 cm (xy)

    def scene_spec(self):
        return scene.SceneSpec(name=self.name, bodies=WRENCH_BODIES, pairs=WRENCH_PAIRS)

    def wrench_layout(self, wrench_pos: jax.Array, peg_pos: jax.Array, settled_qpos: jax.Array, episode: dict) -> tuple:
        """`layout`: the wrench's frame at `wrench_pos` (3,) (its settled orientation kept: `_set_obj_xyz`), the
        peg body at `peg_pos` (3,); `episode` the family's constants."""
        nut = self.qpos_address("nutjoint")
        return settled_qpos.at[nut : nut + 3].set(wrench_pos), {"peg": peg_pos}, episode

    def object_pose(self, data: mjx.Data) -> tuple[jax.Array, jax.Array]:
        return data.site_xpos[self.mj_model.site("RoundNut-8").id], data.xquat[self.mj_model.body("RoundNut").id]

    def live_extra(self, data):
        return {"ring": data.site_xpos[self.mj_model.site("RoundNut").id]}

    def reference_live(self, ref):
        return {"ring": recorded_body_point(ref, "RoundNut", np.zeros(3))}
