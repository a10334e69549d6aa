"""hammer-v3 (docs/tasks.md): pick the hammer up by its handle and drive the nail into the block (> 9 cm).

The hammer (a free body: handle capsule along x, head at x 0.16 with two striking cylinders across it, along
y) lies on the table; the block (`box`, fixed at (0.24, 0.85, 0)) holds the nail on a slide along +y
(`NailSlideJoint`, [0, 0.1]). Measured in Meta-World under the scripted policy (4 episodes): the pads and
claws touch the handle; the handle and the head's cylinders touch the table; the head's +y striking
cylinder touches the nail's head disc (6-9 steps). MJX's cylinder-cylinder collision is an iterative SDF
search, so that contact is made between two boxes of the same extent (`hammer_face`, `nail_head`): the
striking face and the nail head are squares circumscribing Meta-World's discs (the expert strikes within
1 cm of the nail's axis, well inside both discs). The block and the nail's shaft are visual. Meta-World's
elliptic cone and condim 4 keep the lifted hammer level in the grasp (the pyramidal cone let it pitch up to
29 deg about the fingers' axis; docs/tasks.md).
"""

import jax.numpy as jnp

from envs import rewards, scene
from envs.registry import register
from envs.sawyer import SawyerEnv, recorded_qpos_address

HANDLE_HALF_LENGTH = 0.07  # HAMMER_HANDLE_LENGTH / 2: the grasp point follows the hand in x within this
HEAD_OFFSET = (0.16, 0.06, 0.0)  # the reward's hammer head: obs[4:7] + this
HEAD_RADIUS = 0.02  # `_reward_pos`: the head within 2 cm of the target
HEAD_MARGIN = 0.2
HEAD_LIFTED_Z = 0.02  # ... and the 0.1 bonus for a head above z 0.02
LIFT_WEIGHT, HIT_WEIGHT = 0.1, 0.9
QUAT_TOLERANCE = 0.4  # `_reward_quat`: 1 - |quat - (1, 0, 0, 0)| / 0.4, floored at 0
NAIL_DRIVEN = 0.09  # success: NailSlideJoint beyond 9 cm
BOX_POS = (0.24, 0.85, 0.0)  # reset_model sets body `box` here (its MJCF position)
GOAL = (0.0, -0.11, 0.11)  # site `goal` on `box`: the target

# Meta-World's `hmr_col` class: solref (0.01, 1), solimp (0.99, 0.99, 0.01), default friction, condim 3.
_COL = scene.object_contact()
# Inertials from Meta-World's compiled model (masses given per collision geom, inertia from them).
HAMMER_BODIES = f"""
    <body name="hammerbody" pos="0 0.6 0.02">
      <freejoint name="hammerjoint"/>
      <body name="hammer">
        <inertial pos="0.145454545 0 0" quat="-2.59856474e-05 0.707035835 -2.59804338e-05 0.707177719" mass="1.1"
                  diaginertia="0.00551807827 0.00367167841 0.00240685255"/>
        <geom name="HammerHandle" type="capsule" euler="0 1.57 0" size="0.02 0.14" rgba=".6 .1 .1 1" {_COL}/>
        <geom name="HammerHead" type="cylinder" euler="0 1.57 0" pos="0.16 0 0" size="0.026 0.025" rgba=".7 .7 .7 1" {scene.VISUAL}/>
        <geom type="cylinder" euler="1.57 0 0" pos="0.16 0.026 0" size="0.02 0.015" rgba=".7 .7 .7 1" {scene.VISUAL}/>
        <geom type="cylinder" euler="1.57 0 0" pos="0.16 -0.026 0" size="0.02 0.015" rgba=".7 .7 .7 1" {scene.VISUAL}/>
        <geom name="head_front" type="cylinder" euler="1.57 0 0" pos="0.16 0.056 0" size="0.038 0.016" rgba=".7 .7 .7 1" {_COL}/>
        <geom name="head_back" type="cylinder" euler="1.57 0 0" pos="0.16 -0.056 0" size="0.038 0.016" rgba=".7 .7 .7 1" {_COL}/>
        <geom name="hammer_face" type="box" pos="0.16 0.056 0" size="0.038 0.016 0.038" rgba="0 0 0 0" {_COL}/>
      </body>
    </body>
    <body name="box" pos="{BOX_POS[0]} {BOX_POS[1]} {BOX_POS[2]}">
      <body name="hammerblock">
        <geom type="box" pos="0 0 0.11" size="0.1 0.1 0.11" rgba=".55 .4 .25 1" {scene.VISUAL}/>
        <body name="nail_link" pos="0 -0.21 0.11">
          <inertial pos="0 0.0242553191 0" quat="0.707198896 0.707014654 0 0" mass="0.0885929128"
                    diaginertia="0.000129370037 0.000129370022 2.47871806e-05"/>
          <joint name="NailSlideJoint" type="slide" axis="0 1 0" range="0 0.1" damping="2" armature="0.001"/>
          <geom type="cylinder" euler="1.57 0 0" pos="0 0.057 0" size="0.01 0.06" rgba=".7 .7 .7 1" {scene.VISUAL}/>
          <geom name="nail_head" type="box" size="0.03 0.009 0.03" rgba=".7 .7 .7 1" {_COL}/>
        </body>
      </body>
      <site name="nailHead" pos="0 -0.215 0.11" size="0.005" rgba="0.8 0 0 1"/>
      <site name="goal" pos="{GOAL[0]} {GOAL[1]} {GOAL[2]}" size="0.005" rgba="0 0.8 0 1"/>
    </body>
"""
HAMMER_PAIRS = (
    tuple(("table_top", g) for g in ("HammerHandle", "head_front", "head_back"))
    + scene.finger_pairs("HammerHandle")
    + (("hammer_face", "nail_head"),)
)


@register
class HammerV3(SawyerEnv):
    name = "hammer-v3"
    rand_low = (-0.1, 0.4, 0.0)
    rand_high = (0.1, 0.5, 0.0)
    goal_low = (0.2399, 0.7399, 0.109)
    goal_high = (0.2401, 0.7401, 0.111)
    hand_init_pos = (0.0, 0.4, 0.2)

    def scene_spec(self):
        return scene.SceneSpec(name=self.name, bodies=HAMMER_BODIES, pairs=HAMMER_PAIRS, cone="elliptic", condim=4)

    def layout(self, rand_vec, settled_qpos):
        # The hammer's origin goes to the task vector, z 0 (half the handle in the table: it pops up in
        # the first steps, as in Meta-World); its settled orientation is kept.
        hammer = self.qpos_address("hammerjoint")
        qpos = settled_qpos.at[hammer : hammer + 3].set(rand_vec)
        target = jnp.asarray(BOX_POS) + jnp.asarray(GOAL)
        return qpos, {}, {"target_pos": target, "obj_init_pos": rand_vec}

    def object_pose(self, data):
        return self.body_pose(data, "hammer")

    def second_object_pose(self, data):
        return self.body_pose(data, "nail_link")

    def live_extra(self, data):
        return {"nail": data.qpos[self.qpos_address("NailSlideJoint")]}

    def reference_live(self, ref):
        return {"nail": ref["qpos"][..., recorded_qpos_address(ref, "nail_link")]}

    def reward(self, obs, action, live, episode):
        hand, hammer, target = obs[0:3], obs[4:7], episode["target_pos"]
        head = hammer + jnp.array(HEAD_OFFSET)
        # The caging treats the handle as a sphere: its x follows the hand's while within half the handle.
        grasp_point = hammer.at[0].set(jnp.where(jnp.abs(hammer[0] - hand[0]) < HANDLE_HALF_LENGTH, hand[0], hammer[0]))
        upright = jnp.maximum(1.0 - jnp.linalg.norm(obs[7:11] - jnp.array([1.0, 0.0, 0.0, 0.0])) / QUAT_TOLERANCE, 0.0)
        grasp = rewards.gripper_caging(
            action, grasp_point, episode["obj_init_pos"], live["tcp"], episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.015, pad_success_thresh=0.02, object_reach_radius=0.01, xz_thresh=0.01,
        )
        in_place = LIFT_WEIGHT * (head[2] > HEAD_LIFTED_Z) + HIT_WEIGHT * rewards.tolerance(
            jnp.linalg.norm(target - head), (0.0, HEAD_RADIUS), HEAD_MARGIN
        )
        reward = (2.0 * grasp + 6.0 * in_place) * upright
        success = live["nail"] > NAIL_DRIVEN
        reward = jnp.where(success & (reward > 5.0), 10.0, reward)
        return reward, success.astype(jnp.float32)
