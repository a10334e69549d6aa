"""dial-turn-v3 (`SawyerDialTurnEnvV3`, sawyer_dial.xml; docs/tasks.md): turn the dial (a knob on a hinge about z)
until the point on its rim that starts nearest the robot has swung round to within 7 cm of the goal.

The dial base (`dial`) is a fixture placed per task (its `body_pos`); the knob turns on hinge `knob_Joint_1`.
Meta-World's dial collides through two geoms, the disc (a cylinder, r 5 cm) and the knob's bar across it (a
box); under the expert the claws and pads touch only the bar (measured), so the fingers pair with the bar
alone and the disc is visual.
"""

import jax.numpy as jnp

from envs import rewards, scene
from envs.registry import register
from envs.sawyer import SawyerEnv

DIAL_RADIUS = 0.05  # m; the observed point is centre + DIAL_RADIUS * (sin q, -cos q, 0)
TARGET_OFFSET = (0.0, 0.03, 0.03)  # target = dial + this (Meta-World's `final_pos`)
PUSH_OFFSET = (0.05, 0.02, 0.09)  # `dial_push_position` = observed point + this, where the hand pushes from
TARGET_RADIUS = 0.07  # SawyerDialTurnEnvV3.TARGET_RADIUS: success radius and in-place bound
REACH_RADIUS = 0.005  # Meta-World's `dial_reach_radius`
# The knob body (0.366 kg, Meta-World's inertia from its collision geoms; damping 1, armature 0.001). Meta-World's
# `dial_col` class: condim 3, friction 1/0.005/0.0001, solref (0.01, 1), solimp (0.99, 0.99, 0.01).
DIAL_BODIES = f"""
    <body name="dial" pos="0 0.7 0">
      <body name="knob">
        <inertial pos="0 0 0.0254749" quat="0.5 0.5 -0.5 0.5" mass="0.36554334"
                  diaginertia="0.00041804 0.00034161 0.00028942"/>
        <joint name="knob_Joint_1" type="hinge" axis="0 0 1" range="-3.14 3.14" damping="1" armature="0.001"/>
        <geom type="cylinder" pos="0 0 0.018" size="0.05 0.018" rgba="0.35 0.35 0.35 1" contype="0" conaffinity="0"/>
        <geom name="knob_bar" type="box" pos="0 0 0.051" size="0.015 0.046 0.015" rgba="0.35 0.35 0.35 1"
              {scene.object_contact()}/>
        <geom type="box" pos="0 -0.038 0.062" size="0.004 0.01 0.006" rgba="0.6 0 0 1" contype="0" conaffinity="0"/>
      </body>
    </body>
"""


@register
class DialTurnV3(SawyerEnv):
    name = "dial-turn-v3"
    rand_low = (-0.1, 0.7, 0.0)  # the dial
    rand_high = (0.1, 0.8, 0.0)
    goal_low = (-0.1, 0.73, 0.0299)  # Meta-World's goal_space
    goal_high = (0.1, 0.83, 0.0301)
    hand_init_pos = (0.0, 0.6, 0.2)
    reference_episode_keys = ("dial_push_position",)

    def scene_spec(self):
        return scene.SceneSpec(name=self.name, bodies=DIAL_BODIES, pairs=scene.finger_pairs("knob_bar"))

    def layout(self, rand_vec, settled_qpos):
        # The knob stays at q = 0 (the settle's; Meta-World does not reset it either, and nothing moved it).
        rim = rand_vec + jnp.array([0.0, -DIAL_RADIUS, 0.0])  # the observed point at q = 0
        episode = {
            "target_pos": rand_vec + jnp.array(TARGET_OFFSET),
            "obj_init_pos": rand_vec,
            "dial_push_position": rim + jnp.array(PUSH_OFFSET),  # Meta-World's value at reset, kept for the episode
        }
        return settled_qpos, {"dial": rand_vec}, episode

    def object_pose(self, data):
        dial = self.mj_model.body("dial").id
        q = data.qpos[self.qpos_address("knob_Joint_1")]
        rim = data.xpos[dial] + DIAL_RADIUS * jnp.array([jnp.sin(q), -jnp.cos(q), 0.0])
        return rim, data.xquat[dial]  # the static base's frame: (1, 0, 0, 0)

    def reward(self, obs, action, live, episode):
        obj, tcp, target, push_init = obs[4:7], live["tcp"], episode["target_pos"], episode["dial_push_position"]
        target_to_obj = jnp.linalg.norm(obj - target)
        in_place_margin = jnp.abs(jnp.linalg.norm(push_init - target) - TARGET_RADIUS)
        in_place = rewards.tolerance(target_to_obj, (0.0, TARGET_RADIUS), in_place_margin)
        tcp_to_push = jnp.linalg.norm(obj + jnp.array(PUSH_OFFSET) - tcp)  # from the current push position
        reach_margin = jnp.abs(jnp.linalg.norm(push_init - episode["init_tcp"]) - REACH_RADIUS)
        reach = rewards.tolerance(tcp_to_push, (0.0, REACH_RADIUS), reach_margin, sigmoid="gaussian")
        reach = rewards.hamacher_product(reach, jnp.clip(action[3], 0.0, 1.0))  # a closed gripper
        reward = 10.0 * rewards.hamacher_product(reach, in_place)
        return reward, (target_to_obj <= TARGET_RADIUS).astype(jnp.float32)
