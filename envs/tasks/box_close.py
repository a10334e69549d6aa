"""box-close-v3 (docs/tasks.md): lift the lid by its handle and bring it onto the box (within 8 cm of the goal).

The box (`boxbody`, placed per task at the goal's xy) is open on top; the lid (`boxbodytop`, a free body
turned 90 deg about z, its frame `top_link`) lies on the table at the start. Meta-World's lid collides
through its meshes (MuJoCo collides a mesh by its convex hull) and boxes and capsules that lie inside those
hulls: here the lid is the plate hull's bounding box (`lid_plate`, 23 x 23 cm) and the handle's bar capsule
(`handle_bar`, its radius grown by the pads' 1 mm margin: the expert's fully closed pads, 17.7 mm apart, hold
the 16 mm bar only through that margin; docs/tasks.md). Measured in Meta-World under the scripted policy
(4 episodes): the table touches the plate, the pads and claws the handle; the box's front wall touches the
lid on 1-16 steps. The pairs: table-plate, fingers-bar, and the plate against the box's two long walls
(those it rests on when placed on the box); the handle's legs, the box's other walls and bottom are visual.
"""

import jax.numpy as jnp

from envs import rewards, scene
from envs.objects.bin import open_box_geoms
from envs.registry import register
from envs.sawyer import SawyerEnv

TARGET_RADIUS = 0.08  # success: the lid's frame within 8 cm of the goal (reward 10)
LID_GRASP_OFFSET = (0.0, 0.0, 0.02)  # the reward's handle point: obs[4:7] + this
UPRIGHT_QUAT = (0.707, 0.0, 0.0, 0.707)  # `_reward_quat`'s ideal lid (w, x, y, z): turned 90 deg about z
QUAT_TOLERANCE = 0.2  # 1 - |quat - ideal| / 0.2, floored at 0: multiplies the reward
# `_reward_pos`'s funnel: the hand must stay above 0.04 log(r - 0.02) + 0.4 at xy distance r from the handle.
FUNNEL_RADIUS, FUNNEL_SCALE, FUNNEL_HEIGHT = 0.02, 0.04, 0.4
REACH_RADIUS, REACH_MARGIN = 0.02, 0.5  # the hand within 2 cm of the handle point
PLACE_RADIUS, PLACE_MARGIN = 0.05, 0.25
PLACE_SCALING = (1.0, 1.0, 3.0)  # the placing distance weighs z three times
LIFTED_Z = 0.04  # the 0.2 bonus for a handle point above z 0.04
LIFT_WEIGHT, PLACE_WEIGHT = 0.2, 0.8
LID_Z = 0.02  # init_config obj_init_pos z: the lid's frame (`boxbodytop`) height at reset

# Meta-World's `top_col` class (the lid: condim 4, solref (0.01, 1), solimp (0.99, 0.99, 0.01), default
# friction); the lid's meshes have MuJoCo's defaults, but the boxes and capsules inside them carry most
# contacts, so the plate's hull box gets `top_col`'s. The box is envs/objects/bin.py's.
HANDLE_RADIUS = 0.008 + 0.001  # the bar capsule's radius plus the pads' and claws' margin
_COL = scene.object_contact()
BOX_BODIES = f"""
    <body name="boxbody" pos="0 0.8 0">
      <body name="box">
        <inertial pos="0 0 0.025" quat="0 0.707106781 0 0.707106781" mass="0.15" diaginertia="0.001646 0.00089325 0.00085525"/>
        {open_box_geoms("box", ("front", "back"), ".55 .4 .25 1")}
      </body>
    </body>
    <body name="boxbodytop" pos="0 0.8 0" quat="0.707106781 0 0 0.707106781">
      <freejoint name="lidjoint"/>
      <body name="top_link" pos="0 0 0.075">
        <inertial pos="0 0 0.03128" quat="0.500014085 0.499985915 -0.499985915 0.500014085" mass="0.25"
                  diaginertia="0.00180277285 0.00139051728 0.00109009562"/>
        <geom name="lid_plate" type="box" pos="0 0 -0.00492" size="0.11478 0.11478 0.01076" rgba=".55 .4 .25 1" {_COL}/>
        <geom name="handle_bar" type="capsule" euler="1.57 0 0" pos="0 0 0.082" size="{HANDLE_RADIUS:g} 0.05" rgba=".7 .7 .7 1" {_COL}/>
        <geom type="capsule" pos="0 -0.05 0.043" size="0.008 0.035" rgba=".7 .7 .7 1" contype="0" conaffinity="0"/>
        <geom type="capsule" pos="0 0.05 0.043" size="0.008 0.035" rgba=".7 .7 .7 1" contype="0" conaffinity="0"/>
      </body>
    </body>
"""
BOX_PAIRS = (("table_top", "lid_plate"),) + scene.finger_pairs("handle_bar") + (("lid_plate", "box_front"), ("lid_plate", "box_back"))


@register
class BoxCloseV3(SawyerEnv):
    name = "box-close-v3"
    rand_low = (-0.05, 0.5, 0.02, -0.1, 0.7, 0.133)
    rand_high = (0.05, 0.55, 0.02, 0.1, 0.8, 0.133)
    goal_low = (-0.1, 0.7, 0.133)
    goal_high = (0.1, 0.8, 0.133)
    min_object_goal_xy = 0.25  # Meta-World redraws while lid and box are within 25 cm (xy)
    # reset_model moves the box, then steps the physics once more (frame_skip substeps, the arm still
    # pulled to hand_init_pos) before it places the lid.
    settle_steps = scene.SETTLE_STEPS + 1

    def scene_spec(self):
        return scene.SceneSpec(name=self.name, bodies=BOX_BODIES, pairs=BOX_PAIRS, cone="elliptic", condim=4)

    def layout(self, rand_vec, settled_qpos):
        # The lid keeps its settled orientation (Meta-World's also carries the few 1e-3 that the moved box
        # gives it during the extra step; docs/tasks.md); the box goes to the goal's xy at its own height 0.
        qpos, _, episode = self.object_and_goal_layout("lidjoint", rand_vec, settled_qpos, z=LID_Z)
        target = episode["target_pos"]
        box = jnp.array([target[0], target[1], 0.0])
        return qpos, {"boxbody": box}, episode

    def object_pose(self, data):
        return self.body_pose(data, "top_link")

    def reward(self, obs, action, live, episode):
        hand, target = obs[0:3], episode["target_pos"]
        lid = obs[4:7] + jnp.array(LID_GRASP_OFFSET)
        grab = jnp.clip((jnp.clip(action[3], -1.0, 1.0) + 1.0) / 2.0, 0.0, 1.0)
        upright = jnp.maximum(1.0 - jnp.linalg.norm(obs[7:11] - jnp.array(UPRIGHT_QUAT)) / QUAT_TOLERANCE, 0.0)
        radius = jnp.linalg.norm(hand[:2] - lid[:2])
        funnel = FUNNEL_SCALE * jnp.log(jnp.maximum(radius - FUNNEL_RADIUS, jnp.finfo(jnp.float32).tiny)) + FUNNEL_HEIGHT
        floor = jnp.where(radius <= FUNNEL_RADIUS, 0.0, funnel)
        above_floor = jnp.where(hand[2] >= floor, 1.0, rewards.tolerance(floor - hand[2], (0.0, 0.01), floor / 2.0))
        reach = rewards.tolerance(jnp.linalg.norm(hand - lid), (0.0, REACH_RADIUS), REACH_MARGIN)
        ready = rewards.hamacher_product(above_floor, reach)
        placed = rewards.tolerance(jnp.linalg.norm((target - lid) * jnp.array(PLACE_SCALING)), (0.0, PLACE_RADIUS), PLACE_MARGIN)
        lifted = LIFT_WEIGHT * (lid[2] > LIFTED_Z) + PLACE_WEIGHT * placed
        reward = 2.0 * rewards.hamacher_product(grab, ready) + 8.0 * lifted
        success = jnp.linalg.norm(obs[4:7] - target) < TARGET_RADIUS
        reward = jnp.where(success, 10.0, reward) * upright
        return reward, success.astype(jnp.float32)
