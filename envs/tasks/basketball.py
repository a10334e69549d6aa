"""basketball-v3 (docs/tasks.md): pick the ball up and bring it over the hoop (within 8 cm, z weighted 2x).

The hoop (`basket_goal`, placed per task) is a backboard box and a rim of four capsules (r 1 cm) around
a 9 x 9 cm opening that the ball (r 3 cm) passes; Meta-World's rim is an octagon of eight such capsules.
The ball collides with the table, the fingers, the backboard, the rim and the table's retaining walls
(planes: cheap). Measured in Meta-World under the scripted policy, the ball touches only the table and
the fingers in successful episodes (in a failed one a claw brushes the rim and the dropped ball hits the
retaining walls), so the hand and fingers have no pair with the hoop; its pole is visual.
"""

import jax.numpy as jnp

from envs import rewards, scene
from envs.objects.table_walls import WALL_PLANES, wall_pairs
from envs.sawyer import SawyerEnv
from envs.registry import register

TARGET_RADIUS = 0.08
BALL_Z = 0.03  # Meta-World's init_config obj_init_pos z (the task vector's z is ignored)
HOOP_OFFSET = (0.0, -0.083, 0.25)  # goal site (rim centre) = basket_goal + this
TARGET_Z = 0.3  # the reward's target: 5 cm above the rim

_COL = scene.object_contact()
BASKETBALL_BODIES = WALL_PLANES + f"""
    <body name="bsktball" pos="0 0.6 0.03">
      <freejoint name="objjoint"/>
      <inertial pos="0 0 0" mass="0.1" diaginertia="3.6e-05 3.6e-05 3.6e-05"/>
      <geom name="objGeom" type="sphere" size="0.03" rgba=".7 .35 0 1" {_COL}/>
    </body>
    <body name="basket_goal" pos="0 0.9 0">
      <geom name="backboard" type="box" pos="0 0 0.29" size="0.1 0.01 0.07" rgba=".85 .85 .85 1" {_COL}/>
      <geom type="cylinder" pos="0 0 0.118" size="0.007 0.108" rgba=".5 .5 .5 1" contype="0" conaffinity="0"/>
      <geom type="cylinder" pos="0 0 0.005" size="0.013 0.005" rgba=".5 .5 .5 1" contype="0" conaffinity="0"/>
      <body name="hooplink" pos="{HOOP_OFFSET[0]} {HOOP_OFFSET[1]} {HOOP_OFFSET[2]}">
        <geom type="box" pos="0 0.06 0" size="0.01 0.014 0.004" rgba=".6 0 0 1" contype="0" conaffinity="0"/>
        <geom name="rim_front" type="capsule" fromto="-0.045 -0.045 -0.001 0.045 -0.045 -0.001" size="0.01" rgba=".6 0 0 1" {_COL}/>
        <geom name="rim_back" type="capsule" fromto="-0.045 0.045 -0.001 0.045 0.045 -0.001" size="0.01" rgba=".6 0 0 1" {_COL}/>
        <geom name="rim_left" type="capsule" fromto="-0.045 -0.045 -0.001 -0.045 0.045 -0.001" size="0.01" rgba=".6 0 0 1" {_COL}/>
        <geom name="rim_right" type="capsule" fromto="0.045 -0.045 -0.001 0.045 0.045 -0.001" size="0.01" rgba=".6 0 0 1" {_COL}/>
        <site name="goal" size="0.01" rgba="1 0 0 1"/>
      </body>
    </body>
"""
HOOP_GEOMS = ("backboard", "rim_front", "rim_back", "rim_left", "rim_right")


@register
class BasketballV3(SawyerEnv):
    name = "basketball-v3"
    rand_low = (-0.1, 0.6, 0.0299, -0.1, 0.85, 0.0)
    rand_high = (0.1, 0.7, 0.0301, 0.1, 0.9 + 1e-7, 0.0)
    goal_low = (-0.1, 0.85 - 0.083, 0.2499)
    goal_high = (0.1, 0.9 + 1e-7 - 0.083, 0.2501)
    min_object_goal_xy = 0.15  # Meta-World redraws while ball and basket are within 15 cm (xy)

    def scene_spec(self):
        pairs = (("table_top", "objGeom"),) + scene.finger_pairs("objGeom") + tuple(("objGeom", g) for g in HOOP_GEOMS)
        pairs += wall_pairs("objGeom")
        return scene.SceneSpec(name=self.name, bodies=BASKETBALL_BODIES, pairs=pairs)

    def layout(self, rand_vec, settled_qpos):
        obj_init = jnp.array([rand_vec[0], rand_vec[1], BALL_Z])
        ball = self.qpos_address("objjoint")  # the ball's free joint
        qpos = settled_qpos.at[ball : ball + 3].set(obj_init)
        basket = rand_vec[3:6]
        episode = {"target_pos": basket + jnp.array(HOOP_OFFSET), "obj_init_pos": obj_init}
        return qpos, {"basket_goal": basket}, episode

    def object_pose(self, data):
        return self.body_pose(data, "bsktball")

    def reward(self, obs, action, live, episode):
        obj, tcp, obj_init = obs[4:7], live["tcp"], episode["obj_init_pos"]
        target = episode["target_pos"].at[2].set(TARGET_Z)
        scale = jnp.array([1.0, 1.0, 2.0])
        obj_to_target = jnp.linalg.norm((obj - target) * scale)
        in_place = rewards.tolerance(obj_to_target, (0.0, TARGET_RADIUS), jnp.linalg.norm((obj_init - target) * scale))
        tcp_to_obj = jnp.linalg.norm(obj - tcp)
        grasp = rewards.gripper_caging(
            action, obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.025, pad_success_thresh=0.06, object_reach_radius=0.01, xz_thresh=0.005,
        )
        lifted = (tcp_to_obj < 0.035) & (obs[3] > 0) & (obj[2] - 0.01 > obj_init[2])
        grasp = jnp.where(lifted, 1.0, grasp)
        reward = rewards.hamacher_product(grasp, in_place)
        reward = jnp.where(lifted, reward + 1.0 + 5.0 * in_place, reward)
        reward = jnp.where(obj_to_target < TARGET_RADIUS, 10.0, reward)
        return reward, (obj_to_target <= TARGET_RADIUS).astype(jnp.float32)
