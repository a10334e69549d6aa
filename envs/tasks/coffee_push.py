"""coffee-push-v3 (docs/metaworld.md §2.18): push the mug across the table to the spot under the coffee machine's spout.

Meta-World declares the mug before the robot; here the robot comes first, so the mug's free joint
(`objjoint`) follows the robot's joints in qpos (Meta-World: qpos[0:7]). The machine's button slide is
left out (nothing touches it).
"""

import jax.numpy as jnp

from envs import rewards, scene
from envs.sawyer import SawyerEnv, scipy_quat_from_matrix
from envs.registry import register

MACHINE_OFFSET = (0.0, 0.22, 0.0)  # coffee machine body = goal + this
# The mug's orientation after Meta-World's reset settle (it falls 10 cm and turns about -3.4 deg in yaw;
# measured on the real env, identical for every task). The reset keeps it, so it is placed the same here.
MUG_SETTLED_QUAT = (0.999540272, 0.00470769544, -0.00261290123, -0.0298371295)

# Mug: the collision cylinder (r 2.8 cm, half-height 3.3 cm, 2 mm above the body origin) touches the table
# through a plane-cylinder pair; the fingers touch `mugSide`, a capsule of the same radius whose straight
# part is the cylinder's side (MJX has no box-cylinder collision). The handle (on +x, away from the pushing
# fingers) and the machine are visual: under the scripted policy Meta-World's fingers touch only the body.
MUG_BODIES = """
    <body name="obj" pos="0 0.6 0.1">
      <freejoint name="objjoint"/>
      <inertial pos="0.003091 0 0.035636" quat="0.699747 0.101776 0.101804 0.699737" mass="0.11"
                diaginertia="0.000069 0.000058 0.00005"/>
      <geom name="mugGeom" type="cylinder" pos="0 0 0.035" size="0.028 0.033" rgba="1 1 1 1" contype="0"
            conaffinity="0" friction="1 0.005 0.0001" solref="0.01 1" solimp="0.99 0.99 0.01"/>
      <geom name="mugSide" type="capsule" pos="0 0 0.035" size="0.028 0.033" rgba="1 1 1 0" contype="0"
            conaffinity="0" friction="1 0.005 0.0001" solref="0.01 1" solimp="0.99 0.99 0.01"/>
      <geom type="cylinder" pos="0.034 0 0.042" quat="0.707388 0.706825 0 0" size="0.02 0.005" rgba="1 1 1 1"
            contype="0" conaffinity="0"/>
    </body>
    <body name="coffee_machine" pos="0 0.9 0">
      <geom type="box" pos="0 0 0.115" size="0.1 0.098 0.115" rgba="0.2 0.2 0.2 1" contype="0" conaffinity="0"/>
      <geom type="box" pos="0 0 0.3" size="0.1 0.098 0.07" rgba="0.2 0.2 0.2 1" contype="0" conaffinity="0"/>
      <geom type="box" pos="0 -0.133 0.352" size="0.1 0.05 0.018" rgba="0.2 0.2 0.2 1" contype="0" conaffinity="0"/>
      <geom type="cylinder" pos="0 -0.141 0.152" size="0.016 0.041" rgba="0.5 0.5 0.5 1" contype="0" conaffinity="0"/>
    </body>
"""


@register
class CoffeePushV3(SawyerEnv):
    name = "coffee-push-v3"
    rand_low = (-0.1, 0.55, -0.001, -0.05, 0.7, -0.001)
    rand_high = (0.1, 0.65, 0.001, 0.05, 0.75, 0.001)
    goal_low = (-0.05, 0.7, -0.001)
    goal_high = (0.05, 0.75, 0.001)
    hand_init_pos = (0.0, 0.4, 0.2)
    min_object_goal_xy = 0.15

    def scene_spec(self):
        pairs = (("table_top", "mugGeom"),) + scene.finger_pairs("mugSide")
        return scene.SceneSpec(name=self.name, bodies=MUG_BODIES, pairs=pairs)

    def layout(self, rand_vec, settled_qpos):
        obj_init, target = rand_vec[0:3], rand_vec[3:6]
        mug = self.qpos_address("objjoint")  # the mug's free joint
        qpos = settled_qpos.at[mug : mug + 3].set(obj_init)
        qpos = qpos.at[mug + 3 : mug + 7].set(jnp.array(MUG_SETTLED_QUAT))
        placed = {"coffee_machine": target + jnp.array(MACHINE_OFFSET)}
        return qpos, placed, {"target_pos": target, "obj_init_pos": obj_init}

    def object_pose(self, data):
        body = self.mj_model.body("obj").id
        return data.xpos[body], scipy_quat_from_matrix(data.xmat[body].reshape(3, 3))  # visual `mug` frame = body

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        scale = jnp.array([2.0, 2.0, 1.0])
        target_to_obj = jnp.linalg.norm((obj - target) * scale)
        in_place = rewards.tolerance(target_to_obj, (0.0, 0.05), jnp.linalg.norm((obj_init - target) * scale))
        grasp = rewards.gripper_caging(
            action, obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.02, pad_success_thresh=0.05, object_reach_radius=0.04, xz_thresh=0.05,
            desired_gripper_effort=0.7, medium_density=True,
        )
        reward = rewards.hamacher_product(grasp, in_place)
        near = (jnp.linalg.norm(obj - tcp) < 0.04) & (obs[3] > 0)
        reward = jnp.where(near, reward + 1.0 + 5.0 * in_place, reward)
        reward = jnp.where(target_to_obj < 0.05, 10.0, reward)
        return reward, (jnp.linalg.norm(obj - target) <= 0.07).astype(jnp.float32)
