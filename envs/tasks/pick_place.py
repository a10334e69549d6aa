"""pick-place-v3 (docs/metaworld.md §2.3): pick the cylinder up and carry it to a goal in the air (within 7 cm)."""

import jax.numpy as jnp

from envs import rewards
from envs.objects.cylinder import CylinderEnv
from envs.registry import register


@register
class PickPlaceV3(CylinderEnv):
    name = "pick-place-v3"
    rand_low = (-0.1, 0.6, 0.02, -0.1, 0.8, 0.05)
    rand_high = (0.1, 0.7, 0.02, 0.1, 0.9, 0.3)
    goal_low = (-0.1, 0.8, 0.05)
    goal_high = (0.1, 0.9, 0.3)

    def layout(self, rand_vec, settled_qpos):
        return self.object_and_goal_layout("objjoint", rand_vec, settled_qpos)

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        obj_to_target = jnp.linalg.norm(obj - target)
        in_place = rewards.tolerance(obj_to_target, (0.0, 0.05), jnp.linalg.norm(obj_init - target))
        grasp = rewards.gripper_caging_pick(
            action, obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"]
        )
        reward = rewards.hamacher_product(grasp, in_place)
        lifted = (jnp.linalg.norm(obj - tcp) < 0.02) & (obs[3] > 0) & (obj[2] - 0.01 > obj_init[2])
        reward = jnp.where(lifted, reward + 1.0 + 5.0 * in_place, reward)
        reward = jnp.where(obj_to_target < 0.05, 10.0, reward)
        return reward, (obj_to_target <= 0.07).astype(jnp.float32)
