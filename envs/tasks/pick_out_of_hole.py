"""pick-out-of-hole-v3 (`SawyerPickOutOfHoleEnvV3`, sawyer_pick_out_of_hole.xml; docs/tasks.md): pick the cylinder
up out of a 5.4 cm deep hole in a raised table and carry it to a goal in the air (within 7 cm).

The raised table: four boxes on the table, surface z 0.054, around a 30 x 30 cm hole whose floor is the table
top. Under the expert the hand stays inside the hole, and only the table top (the floor) touches the cylinder
and the fingers (measured), but every goal lies above the front box (y < 0.65), so a policy could drag the
cylinder (and the fingers) out of the hole through the hole's front wall, which Meta-World's collision stops:
the front box (`raised_front`, Meta-World's `table_col` contact parameters: solref (0.005, 0.1), solimp (0.9,
0.95, 0.001)) collides with the fingers, which hold the cylinder. (Not with the cylinder: MJX has no
box-cylinder collision, and its side capsule reaches 2 cm below the cylinder's base.) The side and back boxes,
away from every goal, are visual. The cylinder is envs/objects/cylinder.py's, as light as Meta-World's (10 g,
inertia 1e5: it stays upright), with the cylinder families' elliptic cone and condim 4.
"""

import jax.numpy as jnp

from envs import rewards, scene
from envs.objects.cylinder import CylinderEnv, cylinder_body
from envs.registry import register

TARGET_RADIUS = 0.05  # SawyerXYZEnv.TARGET_RADIUS (the task's own `_TARGET_RADIUS` 0.02 is never read): reward 10 inside
FUNNEL_RADIUS = 0.03  # Meta-World's `threshold`: the reward's floor is 0 within this xy distance of the hole's cylinder
PINCHED = 0.33  # obs[3] below this: the gripper is closed on nothing (Meta-World's `pinched_without_obj`)

# sawyer_pick_out_of_hole.xml: the raised table's boxes (body at (0, 0.6, 0)); the front one collides.
_TABLE_COL = 'friction="1 0.005 0.0001" solref="0.005 0.1" solimp="0.9 0.95 0.001" contype="0" conaffinity="0"'
RAISED_TABLE = f"""
    <body name="raised_table" pos="0 0.6 0">
      <geom name="raised_front" type="box" pos="0 -0.175 0.027" size="0.7 0.225 0.027" rgba="0.6 0.45 0.3 1" {_TABLE_COL}/>
      <geom type="box" pos="0 0.375 0.027" size="0.15 0.025 0.027" rgba="0.6 0.45 0.3 1" {scene.VISUAL}/>
      <geom type="box" pos="-0.425 0.225 0.027" size="0.275 0.175 0.027" rgba="0.6 0.45 0.3 1" {scene.VISUAL}/>
      <geom type="box" pos="0.425 0.225 0.027" size="0.275 0.175 0.027" rgba="0.6 0.45 0.3 1" {scene.VISUAL}/>
    </body>
"""


@register
class PickOutOfHoleV3(CylinderEnv):
    name = "pick-out-of-hole-v3"
    rand_low = (0.0, 0.75, 0.02, -0.1, 0.5, 0.15)  # the cylinder (fixed, in the hole), then the goal
    rand_high = (0.0, 0.75, 0.02, 0.1, 0.6, 0.3)
    goal_low = (-0.1, 0.5, 0.15)  # Meta-World's goal_space: the goal range
    goal_high = (0.1, 0.6, 0.3)
    hand_init_pos = (0.0, 0.6, 0.2)
    mocap_low = (-0.5, 0.40, -0.05)  # Meta-World's hand_low: the fingers reach the hole's floor
    cylinder_body = cylinder_body(0.01, 1e5)
    extra_bodies = RAISED_TABLE
    extra_pairs = scene.finger_pairs("table_top", "raised_front")

    def layout(self, rand_vec, settled_qpos):
        return self.object_and_goal_layout("objjoint", rand_vec, settled_qpos)

    def object_pose(self, data):
        return self.body_pose(data, "obj")

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        obj_to_target = jnp.linalg.norm(obj - target)
        # The floor: a funnel about the cylinder's start that keeps the hand off the hole's rim.
        radius = jnp.linalg.norm(tcp[:2] - obj_init[:2])
        floor = jnp.where(radius <= FUNNEL_RADIUS, 0.0,
                          0.015 * jnp.log(jnp.maximum(radius - FUNNEL_RADIUS, 1e-12)) + 0.15)
        below = rewards.tolerance(jnp.maximum(floor - tcp[2], 0.0), (0.0, 0.01), 0.02)
        above_floor = jnp.where(tcp[2] >= floor, 1.0, below)
        grasp = rewards.gripper_caging(
            action, obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.015, pad_success_thresh=0.02, object_reach_radius=0.01, xz_thresh=0.03,
            desired_gripper_effort=0.1,
        )
        in_place = rewards.tolerance(obj_to_target, (0.0, 0.02), jnp.linalg.norm(obj_init - target))
        reward = rewards.hamacher_product(grasp, in_place)
        grasped = (jnp.linalg.norm(obj - tcp) < 0.04) & (obj[2] - 0.02 > obj_init[2]) & (obs[3] >= PINCHED)
        reward = jnp.where(grasped, reward + 1.0 + 5.0 * rewards.hamacher_product(in_place, above_floor), reward)
        reward = jnp.where(obj_to_target < TARGET_RADIUS, 10.0, reward)
        return reward, (obj_to_target <= 0.07).astype(jnp.float32)
