"""peg-insert-side-v3 (docs/metaworld.md §2.8): pick the peg up and push its head sideways into the hole of a box.

The peg is a free box (long axis world x) with an inertia of 1e5 (Meta-World's), so it effectively only
translates. The box fixture (`box`, turned ~90 deg about z, placed per task) is built from the four
boxes that bound its 6 x 6 cm through-hole (the block under it, the two side blocks, the block over it):
the peg collides with those. Its outer walls and top plate are visual (nothing reaches them from the
hole side). Measured in Meta-World under the scripted policy, only the table and the fingers touch the
peg (success comes as its head reaches the hole's mouth).
"""

import jax.numpy as jnp
import numpy as np

from envs import rewards, scene
from envs.sawyer import SawyerEnv, quat_rotate, recorded_body_point, scipy_quat_from_matrix
from envs.registry import register

TARGET_RADIUS = 0.07
GOAL_OFFSET = (0.03, 0.0, 0.13)  # target = box + this (the hole, 3 cm inside the mouth)
HEAD_LOCAL = np.array([-0.1, 0.0, 0.0])  # site pegHead in the peg frame
BOX_YAW = 1.57  # Meta-World's `euler="0 0 1.57"` (not exactly pi/2)
_ROT = np.array([[np.cos(BOX_YAW), -np.sin(BOX_YAW), 0.0], [np.sin(BOX_YAW), np.cos(BOX_YAW), 0.0], [0.0, 0.0, 1.0]])
# The reward's two "collision boxes" (corner sites in the box frame), as world offsets from the box body.
_BOX_SITES = {
    "brc1": (0.1, -0.11, 0.01), "tlc1": (-0.1, -0.15, 0.096),
    "brc2": (0.1, -0.11, 0.16), "tlc2": (-0.1, -0.17, 0.19),
}
BOX_SITE_OFFSETS = {k: _ROT @ np.asarray(v) for k, v in _BOX_SITES.items()}

_BOX_COL = f'{scene.object_contact()} rgba=".6 .3 .2 1"'
PEG_BODIES = f"""
    <body name="peg" pos="0 0.6 0.03">
      <joint name="pegjoint" type="free" damping="0.005"/>
      <inertial pos="0 0 0" mass="0.1" diaginertia="100000 100000 100000"/>
      <geom name="pegGeom" type="box" euler="0 1.57 0" size="0.015 0.015 0.12" rgba="0.3 1 0.3 1"
            contype="0" conaffinity="0" friction="1 0.005 0.0001" solref="0.02 1" solimp="0.9 0.95 0.001"/>
      <site name="pegHead" pos="-0.1 0 0" size="0.005"/>
      <site name="pegEnd" pos="0.1 0 0" size="0.005"/>
      <site name="pegGrasp" pos="0.03 0 0.01" size="0.005"/>
    </body>
    <body name="box" pos="-0.3 0.6 0" euler="0 0 {BOX_YAW}">
      <geom name="hole_below" type="box" pos="0 0 0.05" size="0.09 0.096 0.05" {_BOX_COL}/>
      <geom name="hole_left" type="box" pos="-0.06 0 0.13" size="0.03 0.096 0.03" {_BOX_COL}/>
      <geom name="hole_right" type="box" pos="0.06 0 0.13" size="0.03 0.096 0.03" {_BOX_COL}/>
      <geom name="hole_above" type="box" pos="0 0 0.175" size="0.09 0.096 0.015" {_BOX_COL}/>
      <geom type="box" pos="0 0 0.195" size="0.09 0.1 0.005" rgba=".6 .3 .2 1" contype="0" conaffinity="0"/>
      <geom type="box" pos="0.095 0 0.1" size="0.005 0.1 0.1" rgba=".6 .3 .2 1" contype="0" conaffinity="0"/>
      <geom type="box" pos="-0.095 0 0.1" size="0.005 0.1 0.1" rgba=".6 .3 .2 1" contype="0" conaffinity="0"/>
      <site name="hole" pos="0 -0.096 0.13" size="0.005"/>
    </body>
"""
HOLE_GEOMS = ("hole_below", "hole_left", "hole_right", "hole_above")


@register
class PegInsertSideV3(SawyerEnv):
    name = "peg-insert-side-v3"
    rand_low = (0.0, 0.5, 0.02, -0.35, 0.4, -0.001)
    rand_high = (0.2, 0.7, 0.02, -0.25, 0.7, 0.001)
    goal_low = (-0.32, 0.4, 0.129)
    goal_high = (-0.22, 0.7, 0.131)
    min_object_goal_xy = 0.1  # Meta-World redraws while peg and box are within 10 cm (never, in range)
    reference_episode_keys = ("peg_head_pos_init",)

    def scene_spec(self):
        pairs = (("table_top", "pegGeom"),) + scene.finger_pairs("pegGeom") + tuple(("pegGeom", g) for g in HOLE_GEOMS)
        return scene.SceneSpec(name=self.name, bodies=PEG_BODIES, pairs=pairs)

    def layout(self, rand_vec, settled_qpos):
        peg, box = rand_vec[0:3], rand_vec[3:6]
        joint = self.qpos_address("pegjoint")  # the peg's free joint
        qpos = settled_qpos.at[joint : joint + 3].set(peg)  # orientation kept (the settled one)
        # Meta-World reads pegHead before moving the peg: the settled default pose, the same for every task.
        settled = self.settled.qpos
        head_init = settled[joint : joint + 3] + quat_rotate(settled[joint + 3 : joint + 7], HEAD_LOCAL)
        episode = {
            "target_pos": box + jnp.array(GOAL_OFFSET),
            "obj_init_pos": peg,
            "peg_head_pos_init": jnp.asarray(head_init, jnp.float32),
        }
        return qpos, {"box": box}, episode

    def object_pose(self, data):
        site = self.mj_model.site("pegGrasp").id
        return data.site_xpos[site], scipy_quat_from_matrix(data.site_xmat[site].reshape(3, 3))

    def live_extra(self, data):
        return {"peg_head": data.site_xpos[self.mj_model.site("pegHead").id]}

    def reference_live(self, ref):
        return {"peg_head": recorded_body_point(ref, "peg", HEAD_LOCAL)}

    def reward(self, obs, action, live, episode):
        obj, tcp, head, target, obj_init = obs[4:7], live["tcp"], live["peg_head"], episode["target_pos"], episode["obj_init_pos"]
        tcp_to_obj = jnp.linalg.norm(obj - tcp)
        scale = jnp.array([1.0, 2.0, 2.0])
        obj_to_target = jnp.linalg.norm((head - target) * scale)
        margin = jnp.linalg.norm((episode["peg_head_pos_init"] - target) * scale)
        in_place = rewards.tolerance(obj_to_target, (0.0, TARGET_RADIUS), margin)
        box = target - jnp.array(GOAL_OFFSET)
        site = {k: box + jnp.asarray(v, jnp.float32) for k, v in BOX_SITE_OFFSETS.items()}
        below = rewards.rect_prism_tolerance(head, site["brc1"], site["tlc1"])
        above = rewards.rect_prism_tolerance(head, site["brc2"], site["tlc2"])
        in_place = rewards.hamacher_product(in_place, rewards.hamacher_product(above, below))
        grasp = rewards.gripper_caging(
            action, obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.0075, pad_success_thresh=0.03, object_reach_radius=0.01, xz_thresh=0.005,
        )
        lifted = (tcp_to_obj < 0.08) & (obs[3] > 0) & (obj[2] - 0.01 > obj_init[2])
        grasp = jnp.where(lifted, 1.0, grasp)
        reward = rewards.hamacher_product(grasp, in_place)
        reward = jnp.where(lifted, reward + 1.0 + 5.0 * in_place, reward)
        reward = jnp.where(obj_to_target <= TARGET_RADIUS, 10.0, reward)
        return reward, (obj_to_target <= TARGET_RADIUS).astype(jnp.float32)
