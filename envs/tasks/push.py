"""push-v3 (docs/metaworld.md §2.2): push the cylinder across the table to a goal within 5 cm."""

import jax.numpy as jnp

from envs import rewards
from envs.objects.cylinder import CylinderEnv
from envs.registry import register


@register
class PushV3(CylinderEnv):
    name = "push-v3"
    rand_low = (-0.1, 0.6, 0.02, -0.1, 0.8, 0.01)
    rand_high = (0.1, 0.7, 0.02, 0.1, 0.9, 0.02)
    goal_low = (-0.1, 0.8, 0.01)
    goal_high = (0.1, 0.9, 0.02)

    def layout(self, rand_vec, settled_qpos):
        return self.object_and_goal_layout("objjoint", rand_vec, settled_qpos, on_table=True)

    def reward(self, obs, action, live, episode):
        obj, tcp, target = obs[4:7], live["tcp"], episode["target_pos"]
        obj_init = episode["obj_init_pos"]
        obj_to_target = jnp.linalg.norm(obj - target)
        in_place = rewards.tolerance(obj_to_target, (0.0, 0.05), jnp.linalg.norm(obj_init - target))
        grasp = rewards.gripper_caging(
            action, obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.015, pad_success_thresh=0.05, object_reach_radius=0.01, xz_thresh=0.005,
        )
        near = (jnp.linalg.norm(obj - tcp) < 0.02) & (obs[3] > 0)
        # Meta-World adds the running reward to itself: 2g + (2g + 1 + 5 ip).
        reward = jnp.where(near, 4.0 * grasp + 1.0 + 5.0 * in_place, 2.0 * grasp)
        reward = jnp.where(obj_to_target < 0.05, 10.0, reward)
        return reward, (obj_to_target <= 0.05).astype(jnp.float32)
