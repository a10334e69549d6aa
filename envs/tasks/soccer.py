"""soccer-v3 (docs/tasks.md): push the ball into the goal (success within 7 cm of the goal point).

The ball is a free sphere (r 2.6 cm, 40 g). The goal (`goal_whole`, placed per task) is visual: measured
in Meta-World under the scripted policy (5 episodes), only the table, the pads and claws (and on 1-2 steps
of 3 episodes the hand) touch the ball, which reaches the goal point in the mouth of the goal before it
meets the net. The ball also collides with the table's retaining walls (envs/objects/table_walls.py: it
rolls, with no rolling friction); the goal's posts are drawn as the boxes bounding Meta-World's collision
meshes. The expert pushes the ball with the closed fingertips, squeezes it into the table and shoots it
forward: that needs Meta-World's elliptic cone and its per-contact condim (4 with the pads and claws, 3
with the table; docs/tasks.md).
"""

import jax.numpy as jnp

from envs import rewards, scene
from envs.objects.table_walls import WALL_PLANES, wall_pairs
from envs.registry import register
from envs.sawyer import SawyerEnv, scipy_quat_from_matrix

TARGET_RADIUS = 0.07  # SawyerSoccerEnvV3.TARGET_RADIUS: reward 10 within it (x-scaled), success within it (unscaled)
OBJ_RADIUS = 0.013  # SawyerSoccerEnvV3.OBJ_RADIUS: the caging's inner pad bound
GRIP_BAND = 0.01  # the gripping band above OBJ_RADIUS
XZ_THRESH = 0.005  # x_z_success_margin
X_SCALING = (3.0, 1.0, 1.0)  # the reward's distances weigh x three times
BALL_Z = 0.03  # init_config obj_init_pos z (the task vector's z is ignored)
GOAL_LINE = 0.1  # in_place is cut once the ball is past target.y - 0.1 (the goal line) ...
GOAL_HALF_WIDTH = 0.1  # ... while more than 0.1 off the target in x (beside the goal)

_COL = scene.object_contact()
_VIS = f'{scene.VISUAL} rgba=".9 .9 .9 1"'
SOCCER_BODIES = WALL_PLANES + f"""
    <body name="soccer_ball" pos="0 0.6 0.03">
      <freejoint name="objjoint"/>
      <inertial pos="0 0 0" mass="0.04" diaginertia="1.0816e-05 1.0816e-05 1.0816e-05"/>
      <geom name="objGeom" type="sphere" size="0.026" rgba="1 1 1 1" {_COL}/>
    </body>
    <body name="goal_whole" pos="0 0.9 0">
      <geom type="box" pos="0.09647 -0.01156 0.07577" quat="0.99237 0.12326 0 0" size="0.00623 0.06907 0.09927" {_VIS}/>
      <geom type="box" pos="-0.09647 -0.01156 0.07577" quat="0.99237 0.12326 0 0" size="0.00623 0.06907 0.09927" {_VIS}/>
      <geom type="box" pos="0 0.03122 0.0825" quat="0.42074 0.56831 0.42074 0.56831" size="0.00715 0.08834 0.1027" {_VIS}/>
      <geom type="box" pos="0.00023 -0.02508 0.15932" quat="0 0.70711 0 0.70711" size="0.00568 0.03859 0.09047" {_VIS}/>
    </body>
"""
# Meta-World's contact condim is the larger of the two geoms': 4 with the pads and claws, 3 with the table,
# the walls and the hand (the scene's elliptic cone and condim 4, per-pair 3 where Meta-World has 3).
SOCCER_PAIRS = (
    (("table_top", "objGeom", 3), ("hand_box", "objGeom", 3))
    + scene.finger_pairs("objGeom")
    + tuple(pair + (3,) for pair in wall_pairs("objGeom"))
)


@register
class SoccerV3(SawyerEnv):
    name = "soccer-v3"
    rand_low = (-0.1, 0.6, 0.03, -0.1, 0.8, 0.0)
    rand_high = (0.1, 0.7, 0.03, 0.1, 0.9, 0.0)
    goal_low = (-0.1, 0.8, 0.0)
    goal_high = (0.1, 0.9, 0.0)
    min_object_goal_xy = 0.15  # Meta-World redraws while ball and goal are within 15 cm (xy)

    def scene_spec(self):
        return scene.SceneSpec(name=self.name, bodies=SOCCER_BODIES, pairs=SOCCER_PAIRS, cone="elliptic", condim=4)

    def layout(self, rand_vec, settled_qpos):
        qpos, _, episode = self.object_and_goal_layout("objjoint", rand_vec, settled_qpos, z=BALL_Z)
        return qpos, {"goal_whole": episode["target_pos"]}, episode

    def object_pose(self, data):
        body = self.mj_model.body("soccer_ball").id
        return data.xpos[body], scipy_quat_from_matrix(data.xmat[body].reshape(3, 3))

    def reward(self, obs, action, live, episode):
        obj, target, obj_init = obs[4:7], episode["target_pos"], episode["obj_init_pos"]
        scale = jnp.array(X_SCALING)
        target_to_obj = jnp.linalg.norm((obj - target) * scale)
        # The margin is the ball's (scaled) distance from where it started: 0 until it moves.
        in_place = rewards.tolerance(target_to_obj, (0.0, TARGET_RADIUS), jnp.linalg.norm((obj - obj_init) * scale))
        goal_line = target[1] - GOAL_LINE
        wide = (obj[1] > goal_line) & (jnp.abs(obj[0] - target[0]) > GOAL_HALF_WIDTH)
        in_place = jnp.where(wide, jnp.clip(in_place - 2.0 * ((obj[1] - goal_line) / (1.0 - goal_line)), 0.0, 1.0), in_place)
        grasp = rewards.gripper_caging_sweep(
            obj, obj_init, live["tcp"], episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=OBJ_RADIUS, grip_band=GRIP_BAND, xz_thresh=XZ_THRESH,
        )
        reward = 3.0 * grasp + 6.5 * in_place
        reward = jnp.where(target_to_obj < TARGET_RADIUS, 10.0, reward)
        # Success reads the unscaled distance (compute_reward returns it as obj_to_target).
        return reward, (jnp.linalg.norm(obj - target) <= TARGET_RADIUS).astype(jnp.float32)
