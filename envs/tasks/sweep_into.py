"""sweep-into-v3 (docs/metaworld.md §2.12): sweep the cube into the hole of the table (xy within 5 cm of its centre)."""

import jax.numpy as jnp
import numpy as np

from envs import rewards, scene
from envs.objects.cube import CUBE_BODY, CUBE_TABLE_PAIRS, HOLE_CENTRE
from envs.sawyer import SawyerEnv
from envs.registry import register

@register
class SweepIntoV3(SawyerEnv):
    name = "sweep-into-v3"
    rand_low = (-0.1, 0.6, 0.02, -0.001, 0.8399, 0.0199)
    rand_high = (0.1, 0.7, 0.02, 0.001, 0.8401, 0.0201)
    goal_low = (-0.001, 0.8399, 0.0199)
    goal_high = (0.001, 0.8401, 0.0201)
    # Meta-World redraws while the cube is within 15 cm (xy) of the fixed hole centre.
    min_object_goal_xy = 0.15

    @staticmethod
    def object_goal_xy(rand_vec):
        return rand_vec[0:2], np.asarray(HOLE_CENTRE[:2])

    def scene_spec(self):
        # The fingers reach the raised surface (z 0.05 = the mocap floor) and rest on it, as in Meta-World.
        pairs = (
            CUBE_TABLE_PAIRS
            + scene.finger_pairs("objGeom")
            + scene.finger_pairs("table_top")
        )
        return scene.SceneSpec(name=self.name, bodies=CUBE_BODY, pairs=pairs, table="hole")

    def layout(self, rand_vec, settled_qpos):
        # The cube settles from its MJCF pose (z 0.02, inside the 5 cm slab) up onto the surface.
        cube = self.qpos_address("objjoint")
        z_rest = settled_qpos[cube + 2]
        obj_init = jnp.array([rand_vec[0], rand_vec[1], z_rest])
        qpos = settled_qpos.at[cube : cube + 3].set(obj_init)
        return qpos, {}, {"target_pos": jnp.array(HOLE_CENTRE), "obj_init_pos": obj_init}

    def object_pose(self, data):
        return self.body_and_geom_pose(data, "obj", "objGeom")

    def reward(self, obs, action, live, episode):
        obj, tcp, obj_init = obs[4:7], live["tcp"], episode["obj_init_pos"]
        target = jnp.array([HOLE_CENTRE[0], HOLE_CENTRE[1], obj[2]])  # xy distance only
        obj_to_target = jnp.linalg.norm(obj - target)
        in_place = rewards.tolerance(obj_to_target, (0.0, 0.05), jnp.linalg.norm(obj_init - target))
        grasp = rewards.gripper_caging_sweep(
            obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.02, grip_band=0.005, xz_thresh=0.01,
        )
        reward = 2.0 * grasp + 6.0 * rewards.hamacher_product(grasp, in_place)
        reward = jnp.where(obj_to_target < 0.05, 10.0, reward)
        return reward, (obj_to_target <= 0.05).astype(jnp.float32)
