"""reach-wall-v3 (docs/tasks.md): bring the tool-centre point within 5 cm of a goal in the air behind a wall."""

import jax.numpy as jnp

from envs import rewards
from envs.objects.cylinder import FLAT_CYLINDER_BODY, FLAT_CYLINDER_PAIRS, CylinderEnv
from envs.objects.wall import BLOCK_WALL, WALL_PAIRS
from envs.registry import register


@register
class ReachWallV3(CylinderEnv):
    name = "reach-wall-v3"
    rand_low = (-0.05, 0.6, 0.015, -0.05, 0.85, 0.05)
    rand_high = (0.05, 0.65, 0.015, 0.05, 0.9, 0.3)
    goal_low = (-0.05, 0.85, 0.05)
    goal_high = (0.05, 0.9, 0.3)
    cylinder_body = FLAT_CYLINDER_BODY
    cylinder_pairs = FLAT_CYLINDER_PAIRS
    extra_bodies = BLOCK_WALL
    extra_pairs = WALL_PAIRS

    def layout(self, rand_vec, settled_qpos):
        obj = rand_vec[0:3]
        cylinder = self.qpos_address("objjoint")  # the distractor cylinder
        qpos = settled_qpos.at[cylinder : cylinder + 3].set(obj)
        return qpos, {}, {"target_pos": rand_vec[3:6], "obj_init_pos": obj}

    def reward(self, obs, action, live, episode):
        target = episode["target_pos"]
        distance = jnp.linalg.norm(live["tcp"] - target)
        margin = jnp.linalg.norm(episode["hand_init_pos"] - target)
        reward = 10.0 * rewards.tolerance(distance, (0.0, 0.05), margin)
        return reward, (distance <= 0.05).astype(jnp.float32)
