"""button-press-v3 (docs/metaworld.md §2.17): push the button (facing the robot) in past its soft -0.06 limit."""

import jax.numpy as jnp

from envs import rewards, scene
from envs.base import SawyerEnv

BUTTON_QPOS = 9  # the button's slide (axis -y: q < 0 pushes it in, range [-0.06, 0])
BUTTON_START = (0.0, -0.1935, 0.0)  # site `buttonStart` on `box`
HOLE = (0.0, -0.1, 0.0)  # site `hole` on `box`

# The box (`box`) is a fixture placed per task (its `body_pos`); its housing is visual (the hand stays in
# front of it). The fingers touch only the button's cap, a disc (r 4.3 cm, 1.1 cm half-thick along y)
# modelled as a box with the same flat face (MJX has no box-cylinder collision; a capsule would bulge
# 4.3 cm out of the face): exact where the fingers press, near the button's axis. The button is on a
# spring (stiffness 0.5 about q = 0.5) that keeps it pressed against its outer limit.
BUTTON_BODY = """
      <body name="buttonbox">
        <inertial pos="0 0.012 0" quat="0.707107 0 0 0.707107" mass="11.241216" diaginertia="0.112591 0.095289 0.095272"/>
        <geom type="box" pos="0 0.012 0.072" size="0.12 0.102 0.048" rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0 0.012 -0.072" size="0.12 0.102 0.048" rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="-0.073 0.012 0" size="0.047 0.102 0.024" rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0.073 0.012 0" size="0.047 0.102 0.024" rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
        <body name="button">
          <inertial pos="0 -0.1935 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
          <joint name="btnbox_joint" type="slide" axis="0 -1 0" range="-0.06 0" damping="1" stiffness="0.5"
                 springref="0.5"/>
          <geom type="cylinder" pos="0 -0.128 0" quat="0.707388 0.706825 0 0" size="0.021 0.039"
                rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
          <geom name="button_cap" type="box" pos="0 -0.183 0" size="0.043 0.011 0.043" rgba="0.8 0.1 0.1 1"
                contype="0" conaffinity="0" friction="1 0.005 0.0001" solref="0.01 1" solimp="0.99 0.99 0.01"/>
        </body>
      </body>
"""


class ButtonPressV3(SawyerEnv):
    name = "button-press-v3"
    rand_low = (-0.1, 0.85, 0.115)
    rand_high = (0.1, 0.9, 0.115)
    goal_low = (-0.5, 0.40, 0.05)  # Meta-World's goal_space is the hand box
    goal_high = (0.5, 1.0, 0.5)
    hand_init_pos = (0.0, 0.4, 0.2)

    def scene_spec(self):
        bodies = f'<body name="box" pos="0 0.9 0.12">{BUTTON_BODY}</body>'
        return scene.SceneSpec(name=self.name, bodies=bodies, pairs=scene.finger_pairs("button_cap"))

    def layout(self, rand_vec, settled_qpos):
        qpos = settled_qpos.at[BUTTON_QPOS].set(0.0)
        episode = {"target_pos": rand_vec + jnp.array(HOLE), "obj_init_pos": rand_vec}
        return qpos, {"box": rand_vec}, episode

    def object_pose(self, data):
        body = self.mj_model.body("button").id
        return data.xpos[body] + jnp.array([0.0, -0.193, 0.0]), data.xquat[body]

    def reward(self, obs, action, live, episode):
        obj, tcp, target = obs[4:7], live["tcp"], episode["target_pos"]
        tcp_to_obj = jnp.linalg.norm(obj - tcp)
        obj_to_target = jnp.abs(target[1] - obj[1])
        near = rewards.tolerance(tcp_to_obj, (0.0, 0.05), jnp.linalg.norm(obj - episode["init_tcp"]))
        pressed = rewards.tolerance(obj_to_target, (0.0, 0.005), abs(HOLE[1] - BUTTON_START[1]))
        reward = 2.0 * rewards.hamacher_product(jnp.maximum(obs[3], 0.0), near)
        reward = jnp.where(tcp_to_obj <= 0.05, reward + 8.0 * pressed, reward)
        return reward, (obj_to_target <= 0.02).astype(jnp.float32)
