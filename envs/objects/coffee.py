"""The coffee machine and mug of the coffee families (sawyer_coffee.xml; docs/metaworld.md §2.18, docs/tasks.md):
their MJCF, contact geoms and Meta-World's offsets between them.

Meta-World declares the mug before the robot; here the robot comes first, so the mug's free joint
(`objjoint`) follows the robot's joints in qpos (Meta-World: qpos[0:7]). The machine (`coffee_machine`) is a
fixture placed per task (its `body_pos`). `MugEnv` is the base of the mug families (coffee-push, coffee-pull),
which differ only in their ranges and in which end of the mug's path lies under the spout.
"""

import jax
import jax.numpy as jnp

from envs import rewards, scene
from envs.sawyer import SawyerEnv, scipy_quat_from_matrix

# Site `coffee_goal` on the machine: the spot under the spout where the mug stands (machine-local, m).
COFFEE_GOAL = (0.0, -0.22, 0.0)
# Site `buttonStart` on the button body: the centre of the button's front face at q = 0 (machine-local, m).
BUTTON_START = (0.0, -0.22, 0.3)
# The button slide `goal_slidey`'s range is [0, BUTTON_TRAVEL] (+y, into the machine); coffee-button's
# `max_dist` (its pressed target is buttonStart + (0, BUTTON_TRAVEL, 0)).
BUTTON_TRAVEL = 0.03
# The mug's orientation after Meta-World's reset settle (it falls 10 cm and turns about -3.4 deg in yaw;
# measured on the real env, identical for every task). Resets keep it, so it is placed the same here.
MUG_SETTLED_QUAT = (0.999540272, 0.00470769544, -0.00261290123, -0.0298371295)

# Meta-World's `cm_col` class: condim 3, friction 1/0.005/0.0001, solref (0.01, 1), solimp (0.99, 0.99, 0.01).
_COL = scene.object_contact()

# Mug: the collision cylinder (r 2.8 cm, half-height 3.3 cm, 2 mm above the body origin) touches the table
# through a plane-cylinder pair; the fingers touch `mugSide`, a capsule of the same radius whose straight
# part is the cylinder's side (MJX has no box-cylinder collision). The handle (on +x) is visual: under the
# coffee-push and coffee-pull experts Meta-World's fingers touch only the body (docs/tasks.md).
_MUG_GEOMS = f"""
      <inertial pos="0.003091 0 0.035636" quat="0.699747 0.101776 0.101804 0.699737" mass="0.11"
                diaginertia="0.000069 0.000058 0.00005"/>
      <geom name="mugGeom" type="cylinder" pos="0 0 0.035" size="0.028 0.033" rgba="1 1 1 1" {_COL}/>
      <geom name="mugSide" type="capsule" pos="0 0 0.035" size="0.028 0.033" rgba="1 1 1 0" {_COL}/>
      <geom type="cylinder" pos="0.034 0 0.042" quat="0.707388 0.706825 0 0" size="0.02 0.005" rgba="1 1 1 1"
            {scene.VISUAL}/>
"""
# The free mug (coffee-push, coffee-pull): body `obj` at Meta-World's MJCF pose, from which it settles.
FREE_MUG = f"""
    <body name="obj" pos="0 0.6 0.1">
      <freejoint name="objjoint"/>{_MUG_GEOMS}
    </body>
"""

# The machine. Meta-World's main and upper blocks (box (0, 0, 0.115) half-size (0.1, 0.098, 0.115) and box
# (0, 0, 0.3) half-size (0.1, 0.098, 0.07)) are one box here, `machine_block`, their exact union (z 0 to 0.37).
# In front of its upper part stands the button housing, four boxes around the button (machine-local y -0.183 to
# -0.083, z 0.23 to 0.37); `button_housing` is its lower box (z 0.23 to 0.266), which coffee-button's left finger
# meets while the hand presses the button. The spout (a 3.2 cm cylinder below the housing) is visual.
# Meta-World's `cm_col` geoms all collide; the experts never touch the block or the housing (docs/tasks.md).
# coffee-button pairs the gripper with the block (`MACHINE_BLOCK_PAIRS`). The mug families pair nothing of the
# machine: the block and housing against the hand box and fingers (6 box-box pairs) cut coffee-pull's step rate
# to 0.30x (docs/tasks.md), and there the machine stands 12 cm behind the mug, away from every path to the goal,
# so passing through it gains a policy nothing.
_MACHINE_BLOCK = f"""
      <geom name="machine_block" type="box" pos="0 0 0.185" size="0.1 0.098 0.185" rgba="0.38 0.19 0.2 1" {_COL}/>
      <geom type="cylinder" pos="0 -0.141 0.152" size="0.016 0.041" rgba="0.5 0.5 0.5 1" {scene.VISUAL}/>
"""
_HOUSING = f"""
      <geom type="box" pos="0 -0.133 0.352" size="0.1 0.05 0.018" rgba="0.2 0.2 0.2 1" {scene.VISUAL}/>
      <geom name="button_housing" type="box" pos="0 -0.133 0.248" size="0.1 0.05 0.018" rgba="0.2 0.2 0.2 1" {_COL}/>
      <geom type="box" pos="0.069 -0.133 0.3" size="0.031 0.05 0.035" rgba="0.2 0.2 0.2 1" {scene.VISUAL}/>
      <geom type="box" pos="-0.069 -0.133 0.3" size="0.031 0.05 0.035" rgba="0.2 0.2 0.2 1" {scene.VISUAL}/>
"""
# The gripper against the machine's block (coffee-button).
MACHINE_BLOCK_PAIRS = (("hand_box", "machine_block"),) + scene.finger_pairs("machine_block")
# The button (body `cmbutton`, 0.1 kg) on slide `goal_slidey` (+y, range [0, 0.03], damping 1, armature
# 0.001; no spring: it stays where it is pushed). Meta-World's collision geom is a cylinder (r 3.2 cm,
# half-length 3 cm along y); the hand box and the fingers press `coffee_button`, a box with the same front
# face (MJX has no box-cylinder collision; exact near the button's axis, where the expert presses).
_BUTTON_BODY = f"""
      <body name="cmbutton">
        <inertial pos="0 -0.19 0.3" quat="0.707388 0.706825 0 0" mass="0.1" diaginertia="5.56e-05 5.56e-05 5.12e-05"/>
        <joint name="goal_slidey" type="slide" axis="0 1 0" range="0 {BUTTON_TRAVEL}" damping="1" armature="0.001"/>
        <geom type="cylinder" pos="0 -0.19 0.3" quat="0.707388 0.706825 0 0" size="0.032 0.03" rgba="0.65 0.65 0.65 1"
              {scene.VISUAL}/>
        <geom name="coffee_button" type="box" pos="0 -0.19 0.3" size="0.032 0.03 0.032" rgba="0.65 0.65 0.65 0" {_COL}/>
        <site name="buttonStart" pos="{' '.join(str(v) for v in BUTTON_START)}" size="0.005"/>
      </body>
"""


def machine_body(button: bool = False, static_mug: bool = False) -> str:
    """MJCF of the coffee machine, body `coffee_machine` at Meta-World's default pose (0, 0.9, 0).

    Args:
      button: include the button on its slide (coffee-button); the mug families leave it out (under their
        experts the hand brushes it on < 2 steps per episode, measured in Meta-World).
      static_mug: a mug standing under the spout, fixed to the machine (coffee-button: Meta-World's free mug
        rests there and nothing touches it).
    """
    mug = f'<body name="mug" pos="{" ".join(str(v) for v in COFFEE_GOAL)}">{_MUG_GEOMS}</body>' if static_mug else ""
    return f"""
    <body name="coffee_machine" pos="0 0.9 0">{_MACHINE_BLOCK}{_HOUSING}{_BUTTON_BODY if button else ""}{mug}
    </body>
"""


class MugEnv(SawyerEnv):
    """The mug families: the free mug at rand[0:3], the goal at rand[3:6], the machine's spout over one of them.

    Meta-World's coffee-push and coffee-pull share the scene (sawyer_coffee.xml, the button left out here),
    the observation (the mug body's origin and scipy(its visual geom `mug`), whose frame is the body's) and
    the reward v2, word for word.
    """

    min_object_goal_xy = 0.15  # Meta-World redraws while ||mug_xy - goal_xy|| < 0.15
    hand_init_pos = (0.0, 0.4, 0.2)
    cone, condim = "pyramidal", 3  # the scene's friction cone and pair condim (envs/scene.py)

    def spout_spot(self, obj_init: jax.Array, target: jax.Array) -> jax.Array:
        """The point (3,) under the spout, i.e. the machine's `coffee_goal` site: the goal or the mug's start."""
        raise NotImplementedError

    def scene_spec(self):
        pairs = (("table_top", "mugGeom"),) + scene.finger_pairs("mugSide")
        return scene.SceneSpec(name=self.name, bodies=FREE_MUG + machine_body(), pairs=pairs, cone=self.cone, condim=self.condim)

    def layout(self, rand_vec, settled_qpos):
        obj_init, target = rand_vec[0:3], rand_vec[3:6]
        mug = self.qpos_address("objjoint")  # the mug's free joint
        qpos = settled_qpos.at[mug : mug + 3].set(obj_init)
        qpos = qpos.at[mug + 3 : mug + 7].set(jnp.array(MUG_SETTLED_QUAT))
        placed = {"coffee_machine": self.spout_spot(obj_init, target) - jnp.array(COFFEE_GOAL)}
        return qpos, placed, {"target_pos": target, "obj_init_pos": obj_init}

    def object_pose(self, data):
        body = self.mj_model.body("obj").id
        return data.xpos[body], scipy_quat_from_matrix(data.xmat[body].reshape(3, 3))  # visual `mug` frame = body

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        scale = jnp.array([2.0, 2.0, 1.0])  # Meta-World: "Emphasize X and Y errors"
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
