"""pick-place-wall-v3 (`SawyerPickPlaceWallEnvV3`, sawyer_pick_place_wall_v3.xml; docs/tasks.md): pick the cylinder
up, lift it over a wall and place it at a goal in the air behind it (within 7 cm).

Scene: pick-place's cylinder (envs/objects/cylinder.py) and reach-wall's wall (envs/objects/wall.py). Under the
expert only the table and the fingers touch the cylinder (measured, 20 episodes); as in the other -wall families
the wall collides with the gripper and, as in push-wall, with the cylinder's side (a learned policy meets it).
"""

import jax.numpy as jnp

from envs import rewards
from envs.objects.cylinder import CylinderEnv
from envs.objects.wall import BLOCK_WALL, WALL_PAIRS
from envs.registry import register

TARGET_RADIUS = 0.05  # Meta-World's `_TARGET_RADIUS` (in compute_reward), m
MIDPOINT_YZ = (0.77, 0.25)  # the waypoint above the wall: (target.x, 0.77, 0.25)
MIDPOINT_SCALE = (1.0, 1.0, 3.0)  # Meta-World's `in_place_scaling`
PAST_WALL_Y = 0.75  # once the grasped cylinder is beyond the wall (obj.y > this), the goal term counts


@register
class PickPlaceWallV3(CylinderEnv):
    name = "pick-place-wall-v3"
    rand_low = (-0.05, 0.6, 0.015, -0.05, 0.85, 0.05)  # the cylinder, then the goal
    rand_high = (0.05, 0.65, 0.015, 0.05, 0.9, 0.3)
    goal_low = (-0.05, 0.85, 0.05)  # Meta-World's goal_space: the goal range
    goal_high = (0.05, 0.9, 0.3)
    extra_bodies = BLOCK_WALL
    extra_pairs = WALL_PAIRS + (("objSide", "wall"),)  # the cylinder (its capsule side) too

    def layout(self, rand_vec, settled_qpos):
        # Meta-World places the cylinder's centre at the vector's z 0.015, 5 mm into the table (it pops up).
        return self.object_and_goal_layout("objjoint", rand_vec, settled_qpos)

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        midpoint = jnp.array([target[0], MIDPOINT_YZ[0], MIDPOINT_YZ[1]])
        scale = jnp.array(MIDPOINT_SCALE)
        obj_to_target = jnp.linalg.norm(obj - target)
        in_place_midpoint = rewards.tolerance(
            jnp.linalg.norm((obj - midpoint) * scale), (0.0, TARGET_RADIUS), jnp.linalg.norm((obj_init - midpoint) * scale)
        )
        in_place_target = rewards.tolerance(obj_to_target, (0.0, TARGET_RADIUS), jnp.linalg.norm(obj_init - target))
        grasp = rewards.gripper_caging(
            action, obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.015, pad_success_thresh=0.05, object_reach_radius=0.01, xz_thresh=0.005, low_density=True,
        )
        base = rewards.hamacher_product(grasp, in_place_midpoint)
        lifted = (jnp.linalg.norm(obj - tcp) < 0.02) & (obs[3] > 0) & (obj[2] - 0.015 > obj_init[2])
        carried = jnp.where(obj[1] > PAST_WALL_Y, base + 5.0 + 3.0 * in_place_target, base + 1.0 + 4.0 * in_place_midpoint)
        reward = jnp.where(lifted, carried, base)
        reward = jnp.where(obj_to_target < TARGET_RADIUS, 10.0, reward)
        return reward, (obj_to_target <= 0.07).astype(jnp.float32)
