"""door-open-v3 (docs/metaworld.md §2.4): swing the door open (handle x within 8 cm of the goal) by hooking its handle."""

import jax.numpy as jnp
import numpy as np

from envs import rewards, scene
from envs.base import SawyerEnv, scipy_quat_from_matrix

DOOR_QPOS = 9  # the door hinge (0 closed, opening is negative, range [-2, 0])

# The safe (`door`) is a fixture placed per task (its `body_pos`); its frame is visual (the hand stays in
# front of it). The fingers touch the handle: the post (along y) and the two coaxial grip cylinders
# (along x), as capsules of the same radius and straight length (MJX has no box-cylinder collision).
# The door panel (touched in door-close) and the handle base stay out of the fingers' reach behind the grip. Site `handle` is
# the centre and frame of Meta-World's visual handle mesh (the observed point).
DOOR_BODIES = """
    <body name="door" pos="0 0.9 0.15">
      <geom name="door_frame_side" type="box" pos="-0.204 0 0" size="0.016 0.106 0.15" rgba="0.3 0.32 0.35 1"
            contype="0" conaffinity="0" friction="1 0.005 0.0001" solref="0.01 1" solimp="0.99 0.99 0.01"/>
      <geom type="box" pos="0.204 0 0" size="0.016 0.106 0.15" rgba="0.3 0.32 0.35 1" contype="0" conaffinity="0"/>
      <geom type="box" pos="0 0 0.138" size="0.188 0.106 0.012" rgba="0.3 0.32 0.35 1" contype="0" conaffinity="0"/>
      <geom type="box" pos="0 0 -0.138" size="0.189 0.106 0.012" rgba="0.3 0.32 0.35 1" contype="0" conaffinity="0"/>
      <geom type="box" pos="0 0.094 0" size="0.188 0.012 0.126" rgba="0.3 0.32 0.35 1" contype="0" conaffinity="0"/>
      <body name="door_link" pos="-0.185 -0.1 0">
        <inertial pos="0.223702 -0.020428 0" quat="0.555446 0.555434 0.437591 0.437592" mass="2.22982"
                  diaginertia="0.043618 0.037338 0.01169"/>
        <joint name="doorjoint" type="hinge" axis="0 0 1" range="-2 0" damping="2" armature="0.001"/>
        <geom name="door_panel" type="box" pos="0.185 0 0" size="0.18 0.01 0.123" rgba="0.3 0.32 0.35 1" contype="0"
              conaffinity="0" friction="1 0.005 0.0001" solref="0.01 1" solimp="0.99 0.99 0.01"/>
        <geom type="cylinder" pos="0.325 -0.006 0" quat="0.707388 0.706825 0 0" size="0.028 0.012"
              rgba="0.75 0.75 0.75 1" contype="0" conaffinity="0"/>
        <geom name="handle_post" type="capsule" pos="0.325 -0.065 0" quat="0.707388 0.706825 0 0" size="0.013 0.047"
              rgba="0.75 0.75 0.75 1" contype="0" conaffinity="0" friction="1 0.005 0.0001" solref="0.01 1" solimp="0.99 0.99 0.01"/>
        <geom name="handle_grip" type="capsule" pos="0.381 -0.12 0" quat="0.707388 0 0.706825 0" size="0.019 0.075"
              rgba="0.75 0.75 0.75 1" contype="0" conaffinity="0" friction="1 0.005 0.0001" solref="0.01 1" solimp="0.99 0.99 0.01"/>
        <geom name="handle_knob" type="capsule" pos="0.395 -0.12 0" quat="0.707388 0 0.706825 0" size="0.023 0.054"
              rgba="0.75 0.75 0.75 1" contype="0" conaffinity="0" friction="1 0.005 0.0001" solref="0.01 1" solimp="0.99 0.99 0.01"/>
        <site name="handle" pos="0.37572163 -0.107139895 0.0000359487" quat="0.15117109 0.6907585 -0.15062097 0.69087866"
              size="0.005"/>
      </body>
    </body>
"""


class DoorOpenV3(SawyerEnv):
    name = "door-open-v3"
    rand_low = (0.0, 0.85, 0.15)
    rand_high = (0.1, 0.95, 0.15)
    goal_low = (-0.3, 0.4, 0.1499)
    goal_high = (-0.2, 0.5, 0.1501)

    def scene_spec(self):
        return scene.SceneSpec(
            name=self.name,
            bodies=DOOR_BODIES,
            pairs=scene.finger_pairs("handle_post", "handle_grip", "handle_knob"),
        )

    def layout(self, rand_vec, settled_qpos):
        qpos = settled_qpos.at[DOOR_QPOS].set(0.0)
        episode = {"target_pos": rand_vec + jnp.array([-0.3, -0.45, 0.0]), "obj_init_pos": rand_vec}
        return qpos, {"door": rand_vec}, episode

    def object_pose(self, data):
        site = self.mj_model.site("handle").id
        return data.site_xpos[site], scipy_quat_from_matrix(data.site_xmat[site].reshape(3, 3))

    def reward(self, obs, action, live, episode):
        theta = live["qpos"][DOOR_QPOS]
        grab = (jnp.clip(action[3], -1.0, 1.0) + 1.0) / 2.0
        hand, door = obs[0:3], obs[4:7] + jnp.array([-0.05, 0.0, 0.0])
        radius = jnp.linalg.norm(hand[:2] - door[:2])
        floor = jnp.where(radius <= 0.12, 0.0, 0.04 * jnp.log(jnp.maximum(radius - 0.12, 1e-12)) + 0.4)
        above = jnp.where(
            hand[2] >= floor, 1.0, rewards.tolerance(floor - hand[2], (0.0, 0.01), floor / 2.0)
        )
        in_place = rewards.tolerance(jnp.linalg.norm(hand - door - jnp.array([0.05, 0.03, -0.01])), (0.0, 0.06), 0.5)
        ready = rewards.hamacher_product(above, in_place)
        opened = 0.2 * (theta < -np.pi / 90.0) + 0.8 * rewards.tolerance(
            np.pi / 2.0 + np.pi / 6.0 + theta, (0.0, 0.5), np.pi / 3.0
        )
        reward = 2.0 * rewards.hamacher_product(ready, grab) + 8.0 * opened
        success = jnp.abs(obs[4] - episode["target_pos"][0]) <= 0.08
        return jnp.where(success, 10.0, reward), success.astype(jnp.float32)
