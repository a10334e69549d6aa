"""bin-picking-v3 (docs/tasks.md): pick the cube out of the left bin and bring it to the right bin (within 5 cm).

Both bins are envs/objects/bin.py's open box, fixed: `bin_start` at (-0.12, 0.7, 0), `bin_goal` at
(0.12, 0.7, 0), whose origin (the bottom's centre on the table) is the target. Measured in Meta-World under
the scripted policy (5 episodes): the cube touches only the start bin's bottom and the pads and claws
(success comes as the cube is lowered into the goal bin, before it lands). The pairs: those, and the
cube against the goal bin's bottom and the table (where a released cube lands); the bins' walls are visual.
"""

import jax.numpy as jnp

from envs import rewards, scene
from envs.objects.bin import open_box_geoms
from envs.registry import register
from envs.sawyer import SawyerEnv

TARGET_RADIUS = 0.05  # SawyerXYZEnv.TARGET_RADIUS: reward 10 inside, success within
BIN_START, BIN_GOAL = (-0.12, 0.7, 0.0), (0.12, 0.7, 0.0)  # the bins' bodies; the target is bin_goal's origin
# The reward's two funnels (around the cube's start and the goal): the hand above 0.02 ln(r - 0.03) + 0.2.
FUNNEL_RADIUS, FUNNEL_SCALE, FUNNEL_HEIGHT = 0.03, 0.02, 0.2
FLOOR_MARGIN = 0.05
NEAR_OBJECT = 0.04  # grasp_success: the hand within 4 cm of the cube,
PINCHED = 0.43  # the gripper not closed past obs[3] 0.43 (closed on nothing),
LIFT = 0.02  # and the cube 2 cm above its start
GRIPPER_EFFORT = 0.7  # the caging's desired gripper effort

_COL = scene.object_contact()
_fmt = lambda v: " ".join(f"{x:g}" for x in v)
# The cube: Meta-World's `obj_col` (condim 4, solref (0.01, 1), solimp (0.99, 0.99, 0.01)), 0.1 kg.
BIN_BODIES = f"""
    <body name="obj" pos="-0.12 0.7 0.04">
      <freejoint name="objjoint"/>
      <inertial pos="0 0 0" mass="0.1" diaginertia="2.66666667e-05 2.66666667e-05 2.66666667e-05"/>
      <geom name="objGeom" type="box" size="0.02 0.02 0.02" rgba="0 .6 .2 1" {_COL}/>
    </body>
    <body name="bin_start" pos="{_fmt(BIN_START)}">
        {open_box_geoms("bin_start", ("bottom",), ".6 .15 .15 1")}
    </body>
    <body name="bin_goal" pos="{_fmt(BIN_GOAL)}">
        {open_box_geoms("bin_goal", ("bottom",), ".15 .15 .6 1")}
    </body>
"""
BIN_PAIRS = tuple(("objGeom", g) for g in ("bin_start_bottom", "bin_goal_bottom")) + (("table_top", "objGeom"),) + scene.finger_pairs("objGeom")


@register
class BinPickingV3(SawyerEnv):
    name = "bin-picking-v3"
    rand_low = (-0.21, 0.65, 0.02, 0.1199, 0.699, -0.001)  # the goal part is drawn but never used
    rand_high = (-0.03, 0.75, 0.02, 0.1201, 0.701, 0.001)
    goal_low = (0.1199, 0.699, -0.001)
    goal_high = (0.1201, 0.701, 0.001)
    mocap_low = (-0.5, 0.4, 0.07)  # Meta-World's hand_low for this task (z 0.07)

    def scene_spec(self):
        return scene.SceneSpec(name=self.name, bodies=BIN_BODIES, pairs=BIN_PAIRS, cone="elliptic", condim=4)

    def layout(self, rand_vec, settled_qpos):
        # The cube goes to the vector's xy at its settled height (on the start bin's bottom), orientation kept.
        cube = self.qpos_address("objjoint")
        obj_init = jnp.array([rand_vec[0], rand_vec[1], settled_qpos[cube + 2]])
        qpos = settled_qpos.at[cube : cube + 3].set(obj_init)
        return qpos, {}, {"target_pos": jnp.asarray(BIN_GOAL, jnp.float32), "obj_init_pos": obj_init}

    def object_pose(self, data):
        return self.body_pose(data, "obj")

    def reward(self, obs, action, live, episode):
        hand, obj, target, obj_init = obs[0:3], obs[4:7], episode["target_pos"], episode["obj_init_pos"]
        target_to_obj = jnp.linalg.norm(obj - target)
        # Meta-World's margin is this distance at the first step (`_target_to_obj_init`): the cube rests
        # until touched, so it is its distance at reset.
        in_place = rewards.tolerance(target_to_obj, (0.0, TARGET_RADIUS), jnp.linalg.norm(obj_init - target))
        radii = jnp.array([jnp.linalg.norm(hand[:2] - obj_init[:2]), jnp.linalg.norm(hand[:2] - target[:2])])
        funnels = FUNNEL_SCALE * jnp.log(jnp.maximum(radii - FUNNEL_RADIUS, jnp.finfo(jnp.float32).tiny)) + FUNNEL_HEIGHT
        floor = jnp.min(jnp.where(radii > FUNNEL_RADIUS, funnels, 0.0))
        above_floor = jnp.where(
            hand[2] >= floor, 1.0, rewards.tolerance(jnp.maximum(floor - hand[2], 0.0), (0.0, 0.01), FLOOR_MARGIN)
        )
        grasp = rewards.gripper_caging(
            action, obj, obj_init, live["tcp"], episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.015, pad_success_thresh=0.05, object_reach_radius=0.01, xz_thresh=0.01,
            desired_gripper_effort=GRIPPER_EFFORT,
        )
        reward = rewards.hamacher_product(grasp, in_place)
        grasped = (jnp.linalg.norm(obj - hand) < NEAR_OBJECT) & (obj[2] - LIFT > obj_init[2]) & ~(obs[3] < PINCHED)
        reward = jnp.where(grasped, reward + 1.0 + 5.0 * rewards.hamacher_product(above_floor, in_place), reward)
        reward = jnp.where(target_to_obj < TARGET_RADIUS, 10.0, reward)
        return reward, (target_to_obj <= TARGET_RADIUS).astype(jnp.float32)
