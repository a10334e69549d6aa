"""disassemble-v3 (docs/tasks.md): lift the wrench's ring off the peg (its handle 15 cm above where it started).

The wrench starts with its ring around the peg. Measured in Meta-World under the scripted policy (4 episodes):
the pads and claws touch the handle's box, the ring's capsules the table and the peg (37-98 steps per
episode: the ring scrapes the peg on its way up); the handle touches the table on up to 76 steps.

Reset: as every family, one contact-free settle (docs/tasks.md, disassemble-v3 "Reset"); Meta-World's settle
starts the wrench from its MJCF pose with the peg already under this task's wrench, and where the peg meets
the ring (21 of its first 50 MT1 tasks) turns it: its reset handle is then up to 177 mm from ours.
"""

import jax.numpy as jnp

from envs import rewards
from envs.objects.wrench import WrenchEnv, grasp_point, upright
from envs.registry import register

LIFT = 0.15  # the target: the wrench's initial frame + (0, 0, 0.15); success once the handle is above it
PEG_ABOVE = 0.03  # the peg body = the wrench's initial frame + (0, 0, 0.03)
RING_ABOVE_TARGET = 0.1  # `_reward_pos` wants the ring's centre 10 cm above the target
PLACE_RADIUS, PLACE_MARGIN = 0.02, 0.2
LIFTED_Z = 0.02  # the 0.1 bonus: the ring's centre above z 0.02
LIFT_WEIGHT, PLACE_WEIGHT = 0.1, 0.9


@register
class DisassembleV3(WrenchEnv):
    name = "disassemble-v3"
    rand_low = (0.0, 0.6, 0.025, -0.1, 0.6, 0.1699)  # the goal part is drawn (and redrawn) but never used
    rand_high = (0.1, 0.75, 0.02501, 0.1, 0.75, 0.1701)
    # Meta-World's goal_space: its goal_low/high (-0.1, 0.6, 0.1699)-(0.1, 0.75, 0.1701) raised 5 mm, around the
    # target's z (obj_init.z + LIFT = 0.175)
    goal_low = (-0.1, 0.6, 0.1749)
    goal_high = (0.1, 0.75, 0.1751)
    hand_init_pos = (0.0, 0.4, 0.2)

    def layout(self, rand_vec, settled_qpos):
        obj_init = rand_vec[0:3]
        peg = obj_init + jnp.array([0.0, 0.0, PEG_ABOVE])
        episode = {"target_pos": obj_init + jnp.array([0.0, 0.0, LIFT]), "obj_init_pos": obj_init}
        return self.wrench_layout(obj_init, peg, settled_qpos, episode)

    def reward(self, obs, action, live, episode):
        hand, target, ring = obs[0:3], episode["target_pos"], live["ring"]
        grasp = rewards.gripper_caging(
            action, grasp_point(hand, obs[4:7]), episode["obj_init_pos"], live["tcp"], episode["init_tcp"],
            live["left_pad"], live["right_pad"],
            obj_radius=0.015, pad_success_thresh=0.02, object_reach_radius=0.01, xz_thresh=0.01,
        )
        error = target + jnp.array([0.0, 0.0, RING_ABOVE_TARGET]) - ring
        in_place = LIFT_WEIGHT * (ring[2] > LIFTED_Z) + PLACE_WEIGHT * rewards.tolerance(
            jnp.linalg.norm(error), (0.0, PLACE_RADIUS), PLACE_MARGIN
        )
        success = obs[6] > target[2]
        reward = jnp.where(success, 10.0, (2.0 * grasp + 6.0 * in_place) * upright(obs[7:11]))
        return reward, success.astype(jnp.float32)
