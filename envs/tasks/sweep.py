"""sweep-v3 (docs/metaworld.md §2.11): sweep the cube sideways along the table to x = 0.5 (within 5 cm of the goal)."""

import jax.numpy as jnp

from envs import rewards, scene
from envs.sawyer import SawyerEnv
from envs.registry import register

GOAL_X, GOAL_Z = 0.5, 0.01

# The cube's body origin is its bottom face (Meta-World observes that point): the box sits at z +0.02.
CUBE_BODY = f"""
    <body name="obj" pos="0 0.6 0.02">
      <freejoint name="objjoint"/>
      <inertial pos="0 0 0.02" mass="0.1" diaginertia="2.66667e-05 2.66667e-05 2.66667e-05"/>
      <geom name="objGeom" type="box" pos="0 0 0.02" size="0.02 0.02 0.02" rgba="0.6 0.4 0.2 1"
            {scene.object_contact()}/>
    </body>
"""


@register
class SweepV3(SawyerEnv):
    name = "sweep-v3"
    rand_low = (-0.1, 0.6, 0.02)
    rand_high = (0.1, 0.7, 0.02)
    goal_low = (0.49, 0.6, 0.0)
    goal_high = (0.51, 0.7, 0.02)

    def scene_spec(self):
        pairs = (("table_top", "objGeom"),) + scene.finger_pairs("objGeom")
        return scene.SceneSpec(name=self.name, bodies=CUBE_BODY, pairs=pairs)

    def layout(self, rand_vec, settled_qpos):
        obj_init = rand_vec  # bottom face at z 0.02: the cube drops 2 cm at the start, as in Meta-World
        cube = self.qpos_address("objjoint")
        qpos = settled_qpos.at[cube : cube + 3].set(obj_init)
        target = jnp.array([GOAL_X, rand_vec[1], GOAL_Z])
        return qpos, {}, {"target_pos": target, "obj_init_pos": obj_init}

    def object_pose(self, data):
        return self.body_pose(data, "obj")

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        obj_to_target = jnp.linalg.norm(obj - target)
        in_place = rewards.tolerance(obj_to_target, (0.0, 0.05), jnp.linalg.norm(obj_init - target))
        grasp = rewards.gripper_caging_sweep(
            obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.02, grip_band=0.01, xz_thresh=0.005,
        )
        reward = 2.0 * grasp + 6.0 * rewards.hamacher_product(grasp, in_place)
        reward = jnp.where(obj_to_target < 0.05, 10.0, reward)
        return reward, (obj_to_target <= 0.05).astype(jnp.float32)
