"""push-wall-v3 (docs/tasks.md): push the cylinder around the end of a wall to a goal behind it (within 7 cm)."""

import jax.numpy as jnp

from envs import rewards
from envs.objects.cylinder import CylinderEnv
from envs.objects.wall import BLOCK_WALL, WALL_PAIRS
from envs.registry import register

TARGET_RADIUS = 0.05
MIDPOINT_XY = (-0.05, 0.77)  # the waypoint beside the wall's left end (z: the object's own)


@register
class PushWallV3(CylinderEnv):
    name = "push-wall-v3"
    rand_low = (-0.05, 0.6, 0.015, -0.05, 0.85, 0.01)
    rand_high = (0.05, 0.65, 0.015, 0.05, 0.9, 0.02)
    goal_low = (-0.05, 0.85, 0.01)
    goal_high = (0.05, 0.9, 0.02)
    extra_bodies = BLOCK_WALL
    extra_pairs = WALL_PAIRS + (("objSide", "wall"),)  # the cylinder (its capsule side) too

    def layout(self, rand_vec, settled_qpos):
        return self.object_and_goal_layout("objjoint", rand_vec, settled_qpos, on_table=True)

    def reward(self, obs, action, live, episode):
        obj, tcp, target = obs[4:7], live["tcp"], episode["target_pos"]
        obj_init = episode["obj_init_pos"]
        midpoint = jnp.array([MIDPOINT_XY[0], MIDPOINT_XY[1], obj[2]])
        scale = jnp.array([3.0, 1.0, 1.0])
        obj_to_target = jnp.linalg.norm(obj - target)
        in_place_midpoint = rewards.tolerance(
            jnp.linalg.norm((obj - midpoint) * scale), (0.0, TARGET_RADIUS), jnp.linalg.norm((obj_init - midpoint) * scale)
        )
        in_place_target = rewards.tolerance(obj_to_target, (0.0, TARGET_RADIUS), jnp.linalg.norm(obj_init - target))
        grasp = rewards.gripper_caging(
            action, obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.015, pad_success_thresh=0.05, object_reach_radius=0.01, xz_thresh=0.005,
        )
        near = (jnp.linalg.norm(obj - tcp) < 0.02) & (obs[3] > 0)
        pushing = jnp.where(obj[1] > 0.75, 2.0 * grasp + 5.0 + 3.0 * in_place_target, 2.0 * grasp + 1.0 + 4.0 * in_place_midpoint)
        reward = jnp.where(near, pushing, 2.0 * grasp)
        reward = jnp.where(obj_to_target < TARGET_RADIUS, 10.0, reward)
        return reward, (obj_to_target <= 0.07).astype(jnp.float32)
