"""push-back-v3 (docs/metaworld.md §2.16): pull the cube back along the table, towards the robot, to a goal within 7 cm."""

import jax.numpy as jnp

from envs import rewards, scene
from envs.sawyer import SawyerEnv
from envs.registry import register

OBJ_RADIUS = 0.007  # Meta-World's OBJ_RADIUS (the caging term's inner bound), not the cube's size
TARGET_RADIUS = 0.05

# A 4 cm cube centred on its body origin: 0.75 kg with Meta-World's diaginertia of 1e5 (it effectively only
# translates), friction 2. Measured in Meta-World under the scripted policy: it touches the table and the
# pads/claws only.
CUBE_BODY = f"""
    <body name="obj" pos="0 0.6 0.02">
      <freejoint name="objjoint"/>
      <inertial pos="0 0 0" mass="0.75" diaginertia="100000 100000 100000"/>
      <geom name="objGeom" type="box" size="0.02 0.02 0.02" rgba="0.6 0.4 0.2 1"
            {scene.object_contact("2 0.1 0.002")}/>
    </body>
"""


@register
class PushBackV3(SawyerEnv):
    name = "push-back-v3"
    rand_low = (-0.1, 0.8, 0.02, -0.1, 0.6, 0.0199)
    rand_high = (0.1, 0.85, 0.02, 0.1, 0.7, 0.0201)
    goal_low = (-0.1, 0.6, 0.0199)
    goal_high = (0.1, 0.7, 0.0201)
    min_object_goal_xy = 0.15  # Meta-World redraws while the cube and goal are within 15 cm (xy)

    def scene_spec(self):
        pairs = (("table_top", "objGeom"),) + scene.finger_pairs("objGeom")
        # Meta-World's elliptic cone and condim 4 (the cube always touches the table): the cube then settles within
        # 0.03 mm of Meta-World's height (pyramidal, condim 3: 0.25 mm low, below goal_space's z range).
        return scene.SceneSpec(name=self.name, bodies=CUBE_BODY, pairs=pairs, cone="elliptic", condim=4)

    def layout(self, rand_vec, settled_qpos):
        return self.object_and_goal_layout("objjoint", rand_vec, settled_qpos, on_table=True)

    def object_pose(self, data):
        return self.body_and_geom_pose(data, "obj", "objGeom")

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        obj_to_target = jnp.linalg.norm(obj - target)
        obj_to_target_init = jnp.linalg.norm(obj_init - target)
        in_place = rewards.tolerance(obj_to_target, (0.0, TARGET_RADIUS), obj_to_target_init)
        grasp = rewards.gripper_caging_sweep(
            obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=OBJ_RADIUS, grip_band=0.003, xz_thresh=0.01,
        )
        reward = rewards.hamacher_product(grasp, in_place)
        pulling = (jnp.linalg.norm(obj - tcp) < 0.01) & (obs[3] > 0) & (obs[3] < 0.55) & (obj_to_target_init - obj_to_target > 0.01)
        reward = jnp.where(pulling, reward + 1.0 + 5.0 * in_place, reward)
        reward = jnp.where(obj_to_target < TARGET_RADIUS, 10.0, reward)
        return reward, (obj_to_target <= 0.07).astype(jnp.float32)
