"""The stick and the thermos that stick-push and stick-pull share (`sawyer_stick_obj.xml`; docs/tasks.md).

The stick is a free 10 x 4 x 4 cm box (20 g, Meta-World's `stick_col` contact parameters); the thermos
(`object`, fixed at (0.2, 0.6, 0)) slides on the table along x and y (`obj_slidex`, `obj_slidey`, range
+-0.2 m, damping 1). Its colliding geoms in Meta-World: the body cylinder (r 6 cm, half-height 10 cm),
the base cylinder, the cap and trim meshes and the handle, a vertical bar (`handle_bar`, 13.5 cm in
front of the axis) held by two horizontal arms (`handle_top`, `handle_bottom`); the stick goes into
the loop they make (site `insertion`). Here the base cylinder is visual and the cap and trim meshes
are left out (measured: nothing touches them under either scripted policy); the body cylinder is a
capsule of the same radius and straight length (`thermos_body`: MJX has no box-cylinder collision;
the stick and the hand meet its side, which is exact; its caps reach 6 cm beyond the flat ends, below
the table and up to where Meta-World's cap is). Which pairs a family keeps is its own (measured per
family).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from mujoco import mjx

from envs import scene
from envs.sawyer import SawyerEnv, scipy_quat_from_matrix

STICK_Z = 0.02  # init_config["stick_init_pos"][2]: the stick's centre on the table (its half-height)
STICK_END = (0.05, 0.0, 0.0)  # site `stick_end` in the stick frame (the end towards +x)
THERMOS_BASE = (0.2, 0.6, 0.0)  # body `object`; `get_body_com("object")` is Meta-World's obj_init_pos
INSERTION = (0.0, -0.09, 0.132)  # site `insertion` (in the handle's loop) on the sliding thermos
HELD_DISTANCE = 0.02  # the rewards' grasp test: tcp within 2 cm of the stick point,
LIFT = 0.01  # the gripper not shut (obs[3] > 0) and the stick 1 cm above its initial height

# Meta-World's classes: `stick_col` (stick_dependencies.xml: solref 0.02, solimp 0.998/0.998/0.001,
# condim 4, default friction) and `therm_col` (thermos_dependencies.xml: solref 0.01, solimp 0.99/0.99/0.01).
_STICK_COL = 'friction="1 0.005 0.0001" solref="0.02 1" solimp="0.998 0.998 0.001" contype="0" conaffinity="0"'
_THERM_COL = scene.object_contact()
# Inertials copied from Meta-World's compiled model (inertia from the group-4 collision geoms, density 1000).
STICK_BODIES = f"""
    <body name="stick" pos="-0.15 0.75 0.02">
      <freejoint name="stickjoint"/>
      <inertial pos="0 0 0" mass="0.02" diaginertia="5.33333333e-06 1.93333333e-05 1.93333333e-05"/>
      <geom name="objGeom" type="box" size="0.05 0.02 0.02" rgba=".15 .3 .5 1" {_STICK_COL}/>
      <site name="stick_end" pos="{STICK_END[0]} {STICK_END[1]} {STICK_END[2]}" size="0.01" rgba="0 0.8 0 1"/>
    </body>
    <body name="object" pos="{THERMOS_BASE[0]} {THERMOS_BASE[1]} {THERMOS_BASE[2]}">
      <body name="thermos">
        <inertial pos="4.2704477e-11 -0.00200501665 0.143154778" quat="0.999998577 -0.00168729821 0 0"
                  mass="3.26780339" diaginertia="0.0286942966 0.0279374401 0.00627956288"/>
        <joint name="obj_slidex" type="slide" axis="1 0 0" range="-0.2 0.2" damping="1" armature="0.001"/>
        <joint name="obj_slidey" type="slide" axis="0 1 0" range="-0.2 0.2" damping="1" armature="0.001"/>
        <geom name="thermos_body" type="capsule" pos="0 0 0.14" size="0.06 0.1" rgba=".45 .56 .52 1" {_THERM_COL}/>
        <geom name="handle_bar" type="box" pos="0 -0.135 0.132" size="0.01 0.005 0.068" rgba=".85 .85 .85 1" {_THERM_COL}/>
        <geom name="handle_top" type="box" pos="0 -0.09 0.195" size="0.01 0.04 0.005" rgba=".85 .85 .85 1" {_THERM_COL}/>
        <geom name="handle_bottom" type="box" pos="0 -0.09 0.069" size="0.01 0.04 0.005" rgba=".85 .85 .85 1" {_THERM_COL}/>
        <geom type="cylinder" pos="0 0 0.02" size="0.062 0.02" rgba=".85 .85 .85 1" {scene.VISUAL}/>
        <site name="insertion" pos="{INSERTION[0]} {INSERTION[1]} {INSERTION[2]}" size="0.005" rgba="1 0 0 1"/>
      </body>
    </body>
"""
STICK_PAIRS = (("table_top", "objGeom"),) + scene.finger_pairs("objGeom")  # what both families need


def boxes_overlap(pos_a: jax.Array, mat_a: jax.Array, half_a: jax.Array, pos_b: jax.Array, mat_b: jax.Array, half_b: jax.Array) -> jax.Array:
    """Whether two oriented boxes intersect (separating-axis test over the 15 candidate axes).

    Args:
      pos_a, pos_b: (3,) box centres, m. mat_a, mat_b: (3, 3) rotations (columns: the box axes in world).
      half_a, half_b: (3,) half-sizes, m.
    Returns:
      () bool. Parallel edge pairs give a zero cross product, which never separates (the face axes do).
    """
    axes = jnp.concatenate([mat_a.T, mat_b.T, jnp.cross(mat_a.T[:, None, :], mat_b.T[None, :, :]).reshape(9, 3)])
    reach_a = jnp.abs(axes @ mat_a) @ half_a
    reach_b = jnp.abs(axes @ mat_b) @ half_b
    return jnp.all(jnp.abs(axes @ (pos_b - pos_a)) <= reach_a + reach_b)


def stick_held(stick: jax.Array, tcp: jax.Array, opening: jax.Array, stick_init: jax.Array) -> jax.Array:
    """Both rewards' grasp test: the stick point (3,) within HELD_DISTANCE of the tcp (3,), the gripper
    opening obs[3] > 0 and the stick LIFT above its initial position (3,). Returns () bool."""
    return (jnp.linalg.norm(stick - tcp) < HELD_DISTANCE) & (opening > 0) & (stick[2] - LIFT > stick_init[2])


class StickEnv(SawyerEnv):
    """Scene, observation and placement of the stick families.

    Class attributes a family sets: `thermos_slides` (2,) the slides' qpos at reset (Meta-World's
    `obj_init_qpos`), `second_offset` (3,) what obs[11:14] adds to the `insertion` site, and
    `extra_pairs`, the family's contact pairs beyond STICK_PAIRS.
    """

    thermos_slides: tuple[float, float]
    second_offset: tuple[float, float, float]
    extra_pairs: tuple[tuple[str, str], ...] = ()
    min_object_goal_xy = 0.1  # Meta-World redraws while rand[0:2] and rand[3:5] are within 10 cm (xy)
    reference_episode_keys = ("stick_init_pos",)

    def scene_spec(self):
        return scene.SceneSpec(name=self.name, bodies=STICK_BODIES, pairs=STICK_PAIRS + self.extra_pairs, cone="elliptic", condim=4)

    def stick_layout(self, rand_vec: jax.Array, settled_qpos: jax.Array, target_z) -> tuple[jax.Array, dict, dict]:
        """`layout`: the stick at (rand[0], rand[1], STICK_Z) (settled orientation kept), the thermos on its
        slides at `thermos_slides`, the target (rand[3], rand[4], target_z)."""
        stick = self.qpos_address("stickjoint")
        stick_init = jnp.array([rand_vec[0], rand_vec[1], STICK_Z])
        qpos = settled_qpos.at[stick : stick + 3].set(stick_init)
        qpos = qpos.at[self.qpos_address("obj_slidex")].set(self.thermos_slides[0])
        qpos = qpos.at[self.qpos_address("obj_slidey")].set(self.thermos_slides[1])
        episode = {
            "target_pos": jnp.array([rand_vec[3], rand_vec[4], target_z]),
            "obj_init_pos": jnp.asarray(THERMOS_BASE, jnp.float32),
            "stick_init_pos": stick_init,
        }
        return qpos, {}, episode

    def object_pose(self, data: mjx.Data) -> tuple[jax.Array, jax.Array]:
        """The stick's body origin and its scipy (x, y, z, w) quaternion."""
        body = self.mj_model.body("stick").id
        return data.xpos[body], scipy_quat_from_matrix(data.xmat[body].reshape(3, 3))

    def second_object_pose(self, data: mjx.Data) -> tuple[jax.Array, jax.Array]:
        """The `insertion` site plus `second_offset`; Meta-World observes no quaternion for it (zeros)."""
        site = self.mj_model.site("insertion").id
        return data.site_xpos[site] + jnp.asarray(self.second_offset), jnp.zeros(4)
