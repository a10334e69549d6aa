"""lever-pull-v3 (docs/metaworld.md §2.15): lift the lever to point straight up (within pi/24), far past its soft limit."""

import jax.numpy as jnp
import numpy as np

from envs import rewards, scene
from envs.sawyer import SawyerEnv, scipy_quat_from_matrix
from envs.registry import register

LEVER_RADIUS = 0.2

# The lever base (`lever`) is a fixture placed per task (its `body_pos`); the base is visual. In Meta-World
# only the hand's collision mesh and the left finger touch the lever (measured under the scripted policy:
# all contacts are with the ball at the arm's end), so the pairs are the hand box and the fingers against
# the ball (plus the fingers against the table). Site `objGeom` is the frame of Meta-World's visual handle mesh (the observed quaternion).
LEVER_BODIES = f"""
    <body name="lever" pos="0 0.88 0">
      <geom type="box" pos="0 0 0.125" size="0.041 0.083 0.125" rgba="0.5 0.5 0.5 1" contype="0" conaffinity="0"/>
      <geom type="box" pos="0 0 0.013" size="0.05 0.092 0.013" rgba="0.5 0.5 0.5 1" contype="0" conaffinity="0"/>
      <body name="lever_link1" pos="0.12 0 0.25">
        <inertial pos="-0.00625 -0.07275 0" quat="0.484445 0.514996 -0.484496 0.515127" mass="0.004"
                  diaginertia="0.000033 0.000032 0.000002"/>
        <joint name="LeverAxis" type="hinge" axis="1 0 0" range="0 1.57" damping="2" armature="0.001"/>
        <geom type="cylinder" quat="0.707388 0 0.706825 0" size="0.038 0.016" rgba="0.3 0.3 0.3 1" contype="0"
              conaffinity="0"/>
        <geom type="cylinder" pos="0 -0.091 0" quat="0.707388 0.706825 0 0" size="0.012 0.1" rgba="0.3 0.3 0.3 1"
              contype="0" conaffinity="0"/>
        <geom name="lever_ball" type="sphere" pos="0 -0.2 0" size="0.03" rgba="0.1 0.3 0.8 1" {scene.object_contact()}/>
        <site name="leverStart" pos="0 -0.2 0" size="0.005"/>
        <site name="objGeom" pos="0 -0.2 0" quat="0.662500039 0.662500039 -0.247171395 0.247171395" size="0.005"/>
      </body>
    </body>
"""


@register
class LeverPullV3(SawyerEnv):
    name = "lever-pull-v3"
    rand_low = (-0.1, 0.7, 0.0)
    rand_high = (0.1, 0.8, 0.0)
    goal_low = (-0.5, 0.40, -0.15)  # Meta-World's goal_space is the hand box
    goal_high = (0.5, 1.0, 0.5)
    hand_init_pos = (0.0, 0.4, 0.2)
    mocap_low = (-0.5, 0.40, -0.15)

    def scene_spec(self):
        # The mocap may go 15 cm below the table top here, so the fingers rest on the table as in Meta-World.
        pairs = (("hand_box", "lever_ball"),) + scene.finger_pairs("lever_ball", "table_top")
        return scene.SceneSpec(name=self.name, bodies=LEVER_BODIES, pairs=pairs)

    def layout(self, rand_vec, settled_qpos):
        qpos = settled_qpos.at[self.qpos_address("LeverAxis")].set(0.0)
        episode = {
            "target_pos": rand_vec + jnp.array([0.12, 0.0, 0.25 + LEVER_RADIUS]),
            "obj_init_pos": rand_vec,
        }
        return qpos, {"lever": rand_vec}, episode

    def object_pose(self, data):
        start, frame = self.mj_model.site("leverStart").id, self.mj_model.site("objGeom").id
        return data.site_xpos[start], scipy_quat_from_matrix(data.site_xmat[frame].reshape(3, 3))

    def reward(self, obs, action, live, episode):
        hand, lever, target = obs[0:3], obs[4:7], episode["target_pos"]
        lever_init = episode["obj_init_pos"] + jnp.array([0.12, -LEVER_RADIUS, 0.25])
        scale, offset = jnp.array([4.0, 1.0, 4.0]), jnp.array([0.0, 0.055, 0.07])
        ready = rewards.tolerance(
            jnp.linalg.norm((hand + offset - lever) * scale), (0.0, 0.02),
            jnp.linalg.norm((episode["init_tcp"] + offset - lever_init) * scale),
        )
        in_place = rewards.tolerance(jnp.linalg.norm(lever - target), (0.0, 0.04), jnp.linalg.norm(lever_init - target))
        # The hinge (axis +x, range [0, 1.57]): lifting the lever up means q -> -pi/2.
        lever_error = jnp.abs(-live["qpos"][self.qpos_address("LeverAxis")] - np.pi / 2.0)
        return 10.0 * rewards.hamacher_product(ready, in_place), (lever_error <= np.pi / 24.0).astype(jnp.float32)
