"""assembly-v3 (docs/tasks.md): pick the wrench up by its handle and put its ring over the peg.

Measured in Meta-World under the scripted policy (4 episodes): the pads and claws touch the handle's box, the
ring's capsules the table; the ring goes down around the peg without touching it (its inner clearance is
9 mm), and success (the ring's centre within 2 cm of the peg's axis, below its top) comes as it does.
"""

import jax.numpy as jnp

from envs import rewards
from envs.objects.wrench import WrenchEnv, grasp_point, upright
from envs.registry import register

PEG_BELOW_TARGET = 0.05  # the peg body = target - (0, 0, 0.05) (the target is the peg's top)
ALIGNED = 0.02  # success: the ring's centre within 2 cm of the target in xy, and below it
# `_reward_pos`'s funnel over the peg: the ring's target height 0.02 ln(r - t) + 0.2 at xy distance r > t.
FUNNEL_SCALE, FUNNEL_HEIGHT = 0.02, 0.2
FUNNEL_THRESHOLD, FUNNEL_THRESHOLD_SUCCESS = 0.01, 0.02  # t, widened once aligned and hooked
PLACE_SCALING = (1.0, 1.0, 3.0)
PLACE_RADIUS, PLACE_MARGIN = 0.02, 0.4
LIFTED_Z = 0.02  # the 0.1 bonus: the ring's centre above z 0.02 (or within t of the peg)
LIFT_WEIGHT, PLACE_WEIGHT = 0.1, 0.9


@register
class AssemblyV3(WrenchEnv):
    name = "assembly-v3"
    rand_low = (0.0, 0.6, 0.02, -0.1, 0.75, 0.1)
    rand_high = (0.0, 0.6, 0.02, 0.1, 0.85, 0.1)
    goal_low = (-0.1, 0.75, 0.1)
    goal_high = (0.1, 0.85, 0.1)

    def layout(self, rand_vec, settled_qpos):
        obj_init, target = rand_vec[0:3], rand_vec[3:6]
        peg = target - jnp.array([0.0, 0.0, PEG_BELOW_TARGET])
        return self.wrench_layout(obj_init, peg, settled_qpos, {"target_pos": target, "obj_init_pos": obj_init})

    def reward(self, obs, action, live, episode):
        hand, target, ring = obs[0:3], episode["target_pos"], live["ring"]
        grasp = rewards.gripper_caging(
            action, grasp_point(hand, obs[4:7]), episode["obj_init_pos"], live["tcp"], episode["init_tcp"],
            live["left_pad"], live["right_pad"],
            obj_radius=0.015, pad_success_thresh=0.02, object_reach_radius=0.01, xz_thresh=0.01, medium_density=True,
        )
        error = target - ring
        radius = jnp.linalg.norm(error[:2])
        success = (radius < ALIGNED) & (error[2] > 0.0)
        threshold = jnp.where(success, FUNNEL_THRESHOLD_SUCCESS, FUNNEL_THRESHOLD)
        funnel = FUNNEL_SCALE * jnp.log(jnp.maximum(radius - threshold, jnp.finfo(jnp.float32).tiny)) + FUNNEL_HEIGHT
        target_height = jnp.where(radius > threshold, funnel, 0.0)
        error = error.at[2].set(target_height - ring[2])
        lifted = (ring[2] > LIFTED_Z) | (radius < threshold)
        placed = rewards.tolerance(jnp.linalg.norm(error * jnp.array(PLACE_SCALING)), (0.0, PLACE_RADIUS), PLACE_MARGIN)
        in_place = LIFT_WEIGHT * lifted + PLACE_WEIGHT * placed
        reward = (2.0 * grasp + 6.0 * in_place) * upright(obs[7:11])
        reward = jnp.where(success, 10.0, reward)
        return reward, success.astype(jnp.float32)
