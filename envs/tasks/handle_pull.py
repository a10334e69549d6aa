"""handle-pull-v3 (docs/metaworld.md §2.13): pull the handle up from its lowest position to within 5 cm of the top."""

import jax.numpy as jnp

from envs import rewards, scene
from envs.sawyer import SawyerEnv
from envs.registry import register

# The housing (`box` -> `hdlprs`) is a fixture placed per task (its `body_pos`); the handle slides on it. The
# grip cylinder (r 2.2 cm, half-length 7 cm along x) is a capsule of the same radius and straight length
# for the fingers (MJX has no box-cylinder collision); the housing's hulls are visual (out of reach of
# the fingers in front of and below the handle).
HANDLE_BODIES = """
    <body name="box" pos="0 0.88 0">
      <geom type="box" pos="0 0.006 0.104" size="0.06 0.09 0.1" rgba="0.3 0.3 0.3 1" contype="0" conaffinity="0"/>
      <site name="goalPress" pos="0 -0.216 0.075" size="0.005"/>
      <site name="goalPull" pos="0 -0.216 0.172" size="0.005"/>
      <body name="hdlprs">
        <body name="handle_link" pos="0 -0.05 0.15">
          <inertial pos="0 -0.1235 0" quat="0.499834 0.499834 -0.500166 0.500166" mass="0.002"
                    diaginertia="7.58316651e-06 5.76983349e-06 2.136e-06"/>
          <joint name="handle_slide" type="slide" axis="0 0 1" range="-0.1 0" damping="30" armature="0.001"/>
          <geom name="handle_lever" type="box" pos="0 -0.081 0" size="0.032 0.075 0.011" rgba="0.1 0.1 0.1 1"
                contype="0" conaffinity="0"/>
          <geom name="handle_grip" type="capsule" pos="0 -0.166 0" quat="0.707107 0 0.707107 0" size="0.022 0.07"
                rgba="0.8 0.1 0.1 1" contype="0" conaffinity="0"/>
          <site name="handleStart" pos="0 -0.166 0.022" size="0.005"/>
          <site name="handleRight" pos="0.05 -0.166 0.014" size="0.005"/>
        </body>
      </body>
    </body>
"""


@register
class HandlePullV3(SawyerEnv):
    name = "handle-pull-v3"
    rand_low = (-0.1, 0.8, -0.001)
    rand_high = (0.1, 0.9, 0.001)
    goal_low = (-0.1, 0.55, 0.04)
    goal_high = (0.1, 0.70, 0.18)

    def scene_spec(self):
        return scene.SceneSpec(
            name=self.name, bodies=HANDLE_BODIES, pairs=scene.finger_pairs("handle_lever", "handle_grip")
        )

    def layout(self, rand_vec, settled_qpos):
        qpos = settled_qpos.at[self.qpos_address("handle_slide")].set(-0.1)  # handle fully down
        goal_pull = jnp.asarray(self.mj_model.site("goalPull").pos)
        episode = {"target_pos": rand_vec + goal_pull, "obj_init_pos": rand_vec}  # obj_init is the box
        return qpos, {"box": rand_vec}, episode

    def object_pose(self, data):
        return data.site_xpos[self.mj_model.site("handleRight").id], jnp.zeros(4)

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        target_to_obj = jnp.abs(target[2] - obj[2])
        in_place = rewards.tolerance(target_to_obj, (0.0, 0.05), jnp.abs(target[2] - obj_init[2]))
        grasp = rewards.gripper_caging(
            action, obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.022, pad_success_thresh=0.05, object_reach_radius=0.01, xz_thresh=0.01,
        )
        reward = rewards.hamacher_product(grasp, in_place)
        # Meta-World compares obj.y with obj_init.z here (always true); kept as is.
        bonus = (jnp.linalg.norm(obj - tcp) < 0.035) & (obs[3] > 0) & (obj[1] - 0.01 > obj_init[2])
        reward = jnp.where(bonus, reward + 1.0 + 5.0 * in_place, reward)
        reward = jnp.where(target_to_obj < 0.05, 10.0, reward)
        return reward, (target_to_obj <= 0.05).astype(jnp.float32)
