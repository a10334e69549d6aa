"""window-open-v3 (docs/metaworld.md §2.9): slide the window pane open (+x) until its handle is within 5 cm of the goal."""

import jax.numpy as jnp

from envs import rewards, scene
from envs.sawyer import SawyerEnv
from envs.registry import register

HANDLE_OPEN_START = (-0.04, -0.095, 0.0)  # site `handleOpenStart` on the pane
TARGET_RADIUS = 0.05

# The window (`window`) is a fixture placed per task (its `body_pos`). In Meta-World only the hand's
# collision mesh touches the window under the scripted policy (measured: every contact is right_hand
# against the vertical handle bar), so the only pair is the hand's box against that bar (a capsule
# along z); the frame, both panes and the handle's arms are visual.
WINDOW_BODIES = """
    <body name="window" pos="-0.1 0.785 0.202">
      <body name="window_frame">
        <geom type="box" pos="-0.216 0 0" size="0.015 0.03 0.181" rgba="0.6 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0 0 -0.192" size="0.25 0.06 0.01" rgba="0.6 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0.216 0 0" size="0.015 0.03 0.181" rgba="0.6 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0 0 -0.166" size="0.201 0.03 0.015" rgba="0.6 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0 0 0.166" size="0.201 0.03 0.015" rgba="0.6 0.1 0.1 1" contype="0" conaffinity="0"/>
        <body name="windowb_a">
          <inertial pos="-0.086769 -0.018869 0" quat="0.731699 0.000001 -0.000001 0.681628" mass="0.637787"
                    diaginertia="0.009462 0.006212 0.00368"/>
          <joint name="window_slide" type="slide" axis="1 0 0" range="0 0.2" damping="2" armature="0.001"/>
          <geom type="capsule" pos="-0.014 -0.06 0.045" quat="0.707388 0.706825 0 0" size="0.008 0.035"
                rgba="0.9 0.9 0.9 1" contype="0" conaffinity="0"/>
          <geom type="capsule" pos="-0.014 -0.06 -0.045" quat="0.707388 0.706825 0 0" size="0.008 0.035"
                rgba="0.9 0.9 0.9 1" contype="0" conaffinity="0"/>
          <geom name="window_handle" type="capsule" pos="-0.014 -0.095 0" size="0.008 0.045" rgba="0.9 0.9 0.9 1"
                contype="0" conaffinity="0" friction="1 0.005 0.0001" solref="0.01 1" solimp="0.99 0.99 0.01"/>
          <geom type="box" pos="-0.104 -0.018 0" size="0.09 0.012 0.15" rgba="0.6 0.8 0.9 0.4" contype="0" conaffinity="0"/>
          <site name="handleOpenStart" pos="-0.04 -0.095 0" size="0.005"/>
          <site name="handleCloseStart" pos="0.01 -0.095 0" size="0.005"/>
        </body>
        <body name="windowb_b" pos="0.1 0.013 0">
          <geom type="box" pos="0 -0.005 0" size="0.09 0.012 0.15" rgba="0.6 0.8 0.9 0.4" contype="0" conaffinity="0"/>
        </body>
      </body>
    </body>
"""


@register
class WindowOpenV3(SawyerEnv):
    name = "window-open-v3"
    rand_low = (-0.1, 0.7, 0.16)
    rand_high = (0.1, 0.9, 0.16)
    goal_low = (-0.5, 0.40, 0.05)  # Meta-World's goal_space is the hand box
    goal_high = (0.5, 1.0, 0.5)
    hand_init_pos = (0.0, 0.4, 0.2)

    def scene_spec(self):
        return scene.SceneSpec(name=self.name, bodies=WINDOW_BODIES, pairs=(("hand_box", "window_handle"),))

    def layout(self, rand_vec, settled_qpos):
        qpos = settled_qpos.at[self.qpos_address("window_slide")].set(0.0)  # closed
        episode = {"target_pos": rand_vec + jnp.array([0.2, 0.0, 0.0]), "obj_init_pos": rand_vec}
        return qpos, {"window": rand_vec}, episode

    def object_pose(self, data):
        return data.site_xpos[self.mj_model.site("handleOpenStart").id], jnp.zeros(4)

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        target_to_obj = jnp.abs(obj[0] - target[0])
        margin = jnp.abs(jnp.abs(obj_init[0] - target[0]) - TARGET_RADIUS)  # from the window, not the handle
        in_place = rewards.tolerance(target_to_obj, (0.0, TARGET_RADIUS), margin)
        handle_init = obj_init + jnp.array(HANDLE_OPEN_START)
        reach = rewards.tolerance(
            jnp.linalg.norm(obj - tcp), (0.0, 0.02), jnp.abs(jnp.linalg.norm(handle_init - episode["init_tcp"]) - 0.02)
        )
        reward = 10.0 * rewards.hamacher_product(reach, in_place)
        return reward, (target_to_obj <= TARGET_RADIUS).astype(jnp.float32)
