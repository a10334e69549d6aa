"""peg-unplug-side-v3 (docs/tasks.md): pull the plug out of the wall socket sideways (+x) by 15 cm.

The socket wall (`box`, placed per task; its child `plug_wall` at z 0.099) is Meta-World's five collision
boxes around a 4.4 x 4.4 cm hole; the plug (a free body) sits in it with a 3 cm sphere (`plug_head`) that is
wider than the hole: the four boxes around the hole squeeze it and friction holds the plug in place.
Measured in Meta-World under the scripted policy (5 episodes): that sphere touches the four boxes on every
step; the pads and claws touch the plug's grip box (`plug_grip`) and, on a few steps, its flange and outer
sphere; the flange rubs on the wall's face (up to ~60 steps), and the hand touches the plug on 5-13 steps.
Here: the sphere and the flange against the four boxes, the fingers against the grip box and the outer
sphere, the table against both (where a dropped plug lands). The flange (a cylinder: MJX has no
box-cylinder collision) meets the wall's face as a box of its diameter (`plug_flange`; the disc's
extreme points, which resist the plug's pitching and yawing in the socket, are the box's edges); the
fifth wall box (inside another) is visual. The fingers touch a copy of the grip box grown by the pads' 1 mm
margin (`plug_grip_fingers`): the expert barely closes the gripper (effort 0.1) and drags the plug out by
friction with pads that Meta-World's margin already counts as touching. Meta-World's elliptic cone and
condim 4 (docs/tasks.md).
"""

import jax.numpy as jnp

from envs import rewards, scene
from envs.registry import register
from envs.sawyer import SawyerEnv

TARGET_RADIUS = 0.05  # reward 10 within it
SUCCESS_RADIUS = 0.07
PLUG_OFFSET = (0.044, 0.0, 0.131)  # reset_model: the plug's frame = box + this, unrotated
PULL = (0.15, 0.0, 0.0)  # the target: the plug's initial frame + this
PEG_END = (0.04, 0.0, 0.0)  # site `pegEnd` (the observed point) in the plug frame
PULLED = 0.015  # grasp_success: pegEnd 1.5 cm beyond its start in x ...
OPEN = 0.5  # ... with the gripper more open than obs[3] 0.5
NEAR = 0.035  # and the tcp within 3.5 cm of pegEnd
GRIPPER_EFFORT = 0.8  # the caging's desired gripper effort
FINGER_MARGIN = 0.001  # Meta-World's pads and claws touch from 1 mm away (their margin; MJX makes no margin contacts)

# Meta-World's `plug_col` class: condim 3, solref (0.01, 1), solimp (0.99, 0.99, 0.01), default friction.
_COL = scene.object_contact()
PLUG_BODIES = f"""
    <body name="plug1" pos="-0.252 0.6 0.131">
      <freejoint name="plugjoint"/>
      <body name="plug">
        <inertial pos="-0.012875 0 0" quat="0 0.707125146 0 0.707088416" mass="0.08"
                  diaginertia="0.000130451254 0.00013045125 4.41516629e-05"/>
        <geom name="plug_head" type="sphere" pos="-0.035 0 0" size="0.03" rgba=".8 0 0 1" {_COL}/>
        <geom type="cylinder" euler="0 1.57 0" pos="-0.013 0 0" size="0.045 0.007" rgba=".1 .1 .1 1" {scene.VISUAL}/>
        <geom name="plug_flange" type="box" pos="-0.013 0 0" size="0.007 0.045 0.045" rgba="0 0 0 0" {_COL}/>
        <geom name="plug_end" type="sphere" pos="0.06 0 0" size="0.04" rgba=".1 .1 .1 1" {_COL}/>
        <geom name="plug_grip" type="box" euler="0 1.57 0" pos="0.025 0 0" size="0.038 0.038 0.035" rgba=".1 .1 .1 1" {_COL}/>
        <geom name="plug_grip_fingers" type="box" euler="0 1.57 0" pos="0.025 0 0" size="{0.038 + FINGER_MARGIN:g} {0.038 + FINGER_MARGIN:g} {0.035 + FINGER_MARGIN:g}" rgba="0 0 0 0" {_COL}/>
        <site name="pegHead" pos="-0.04 0 0" size="0.005" rgba="0.8 0 0 1"/>
        <site name="pegEnd" pos="{PEG_END[0]} {PEG_END[1]} {PEG_END[2]}" size="0.005" rgba="0.8 0 0 1"/>
      </body>
    </body>
    <body name="box" pos="-0.3 0.6 0">
      <body name="plug_wall" pos="0 0 0.099">
        <geom name="socket_right" type="box" pos="0 0.061 0.032" size="0.025 0.039 0.022" rgba=".9 .9 .9 1" {_COL}/>
        <geom name="socket_top" type="box" pos="0 0 0.077" size="0.025 0.1 0.023" rgba=".9 .9 .9 1" {_COL}/>
        <geom name="socket_bottom" type="box" pos="0 0 -0.045" size="0.025 0.1 0.055" rgba=".9 .9 .9 1" {_COL}/>
        <geom type="box" pos="0 0.056 -0.016" size="0.025 0.045 0.011" rgba=".9 .9 .9 1" {scene.VISUAL}/>
        <geom name="socket_left" type="box" pos="0 -0.061 0.032" size="0.025 0.039 0.022" rgba=".9 .9 .9 1" {_COL}/>
        <site name="hole" pos="0.02 0 0.03" size="0.005" rgba="0 0.8 0 1"/>
      </body>
    </body>
"""
SOCKET_GEOMS = ("socket_right", "socket_top", "socket_bottom", "socket_left")
PLUG_PAIRS = (
    tuple(("plug_head", g) for g in SOCKET_GEOMS)
    + tuple(("plug_flange", g) for g in SOCKET_GEOMS)
    + scene.finger_pairs("plug_grip_fingers", "plug_end")
    + (("table_top", "plug_grip"), ("table_top", "plug_end"))
)


@register
class PegUnplugSideV3(SawyerEnv):
    name = "peg-unplug-side-v3"
    rand_low = (-0.25, 0.6, -0.001)
    rand_high = (-0.15, 0.8, 0.001)
    goal_low = (-0.25 + 0.194, 0.6, -0.001 + 0.131)  # obj_low + (0.194, 0, 0.131)
    goal_high = (-0.15 + 0.194, 0.8, 0.001 + 0.131)

    def scene_spec(self):
        return scene.SceneSpec(name=self.name, bodies=PLUG_BODIES, pairs=PLUG_PAIRS, cone="elliptic", condim=4)

    def layout(self, rand_vec, settled_qpos):
        # `_set_obj_xyz`: the plug's frame at box + PLUG_OFFSET with the identity orientation.
        plug = self.qpos_address("plugjoint")
        plug_pos = rand_vec + jnp.array(PLUG_OFFSET)
        qpos = settled_qpos.at[plug : plug + 3].set(plug_pos).at[plug + 3 : plug + 7].set(jnp.array([1.0, 0.0, 0.0, 0.0]))
        episode = {"target_pos": plug_pos + jnp.array(PULL), "obj_init_pos": plug_pos + jnp.array(PEG_END)}
        return qpos, {"box": rand_vec}, episode

    def object_pose(self, data):
        return data.site_xpos[self.mj_model.site("pegEnd").id], data.xquat[self.mj_model.body("plug1").id]

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        tcp_to_obj = jnp.linalg.norm(obj - tcp)
        obj_to_target = jnp.linalg.norm(obj - target)
        grasp = rewards.gripper_caging(
            action, obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.025, pad_success_thresh=0.05, object_reach_radius=0.01, xz_thresh=0.005,
            desired_gripper_effort=GRIPPER_EFFORT,
        )
        in_place = rewards.tolerance(obj_to_target, (0.0, TARGET_RADIUS), jnp.linalg.norm(obj_init - target))
        pulled = (obs[3] > OPEN) & (obj[0] - obj_init[0] > PULLED)
        reward = jnp.where(pulled & (tcp_to_obj < NEAR), 1.0 + 2.0 * grasp + 5.0 * in_place, 2.0 * grasp)
        reward = jnp.where(obj_to_target <= TARGET_RADIUS, 10.0, reward)
        return reward, (obj_to_target <= SUCCESS_RADIUS).astype(jnp.float32)
