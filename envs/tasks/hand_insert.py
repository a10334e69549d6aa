"""hand-insert-v3 (`SawyerHandInsertEnvV3`, sawyer_table_with_hole.xml; docs/tasks.md): carry the cube across the
holed table and lower it into the hole, to within 5 cm of a goal 2 cm below the table surface.

Scene: sweep-into's cube and holed table (envs/objects/cube.py). Under the expert the cube touches the slab pieces
and the fingers (measured); the fingers never touch the table (the hand goes down into the hole with the cube), so
unlike sweep-into there are no finger-table pairs (the fingers' `table_top` plane would close the hole).
"""

import jax.numpy as jnp

from envs import rewards, scene
from envs.objects.cube import CUBE_BODY, CUBE_TABLE_PAIRS
from envs.registry import register
from envs.sawyer import SawyerEnv

CUBE_START_Z = 0.05  # init_config obj_init_pos z: the cube is placed at the slab surface height (its centre), m
TARGET_RADIUS = 0.05  # SawyerHandInsertEnvV3.TARGET_RADIUS: in-place bound and success radius, m


@register
class HandInsertV3(SawyerEnv):
    name = "hand-insert-v3"
    rand_low = (-0.1, 0.6, 0.05, -0.04, 0.8, -0.0201)  # the cube, then the goal
    rand_high = (0.1, 0.7, 0.05, 0.04, 0.88, -0.0199)
    goal_low = (-0.04, 0.8, -0.0201)  # Meta-World's goal_space: the goal range
    goal_high = (0.04, 0.88, -0.0199)
    hand_init_pos = (0.0, 0.6, 0.2)
    mocap_low = (-0.5, 0.40, -0.15)  # Meta-World's hand_low: the hand may follow the cube into the hole
    min_object_goal_xy = 0.15  # Meta-World redraws while ||cube_xy - goal_xy|| < 0.15

    def scene_spec(self):
        pairs = CUBE_TABLE_PAIRS + scene.finger_pairs("objGeom")
        return scene.SceneSpec(name=self.name, bodies=CUBE_BODY, pairs=pairs, table="hole")

    def layout(self, rand_vec, settled_qpos):
        # Meta-World places the cube's centre at z 0.05, 2 cm into the slab (the task vector's z is ignored); the
        # contact pushes it up onto the surface during the first steps.
        cube = self.qpos_address("objjoint")
        obj_init = jnp.array([rand_vec[0], rand_vec[1], CUBE_START_Z])
        qpos = settled_qpos.at[cube : cube + 3].set(obj_init)
        return qpos, {}, {"target_pos": rand_vec[3:6], "obj_init_pos": obj_init}

    def object_pose(self, data):
        return self.body_pose(data, "obj")

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        target_to_obj = jnp.linalg.norm(obj - target)
        in_place = rewards.tolerance(target_to_obj, (0.0, TARGET_RADIUS), jnp.linalg.norm(obj_init - target))
        grasp = rewards.gripper_caging(
            action, obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.015, pad_success_thresh=0.05, object_reach_radius=0.01, xz_thresh=0.005,
        )
        reward = rewards.hamacher_product(grasp, in_place)
        near = (jnp.linalg.norm(obj - tcp) < 0.02) & (obs[3] > 0)
        reward = jnp.where(near, reward + 1.0 + 7.0 * in_place, reward)
        reward = jnp.where(target_to_obj < TARGET_RADIUS, 10.0, reward)
        return reward, (target_to_obj <= TARGET_RADIUS).astype(jnp.float32)
