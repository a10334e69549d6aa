"""shelf-place-v3 (docs/tasks.md): pick the cube up and put it on the shelf's middle board (within 7 cm).

The cube (half-size 2 cm, 10 g) has Meta-World's inertia of 1e5, so it effectively only translates. The
shelf (`shelf`, placed per task) is visual except its middle board, which the cube collides with so a
cube released there rests on it. Measured in Meta-World (per substep, its first 20 MT1 tasks, scripted and
noisy expert): the table and the fingers touch the cube; the middle board touches it in 6 scripted and 2
noisy episodes (a cube that slips out over the board), the right claw/pad the middle board only late in 3
(two of them Meta-World's own scripted failures); the other shelf boxes are never touched.

The grasp follows Meta-World's: its elliptic friction cone, and the fingers touch a copy of the cube grown
by the pads' 1 mm margin (`objGeom_fingers`; MJX makes no margin contacts). Without the margin the cube
sits 3 mm lower between the fingers from lift-off; with a pyramidal cone it slides further; under action
noise either alone lets it pass the expert's re-grasp threshold on a task Meta-World completes
(benchmarks/RESULTS.md §13; Meta-World itself with a pyramidal cone fails the same task). The pairs keep
condim 3 where Meta-World's cube contacts have 4: torsional friction cannot act on a cube that cannot turn
(measured: the same first-success steps on 60 noisy and noise-free expert episodes; ~13 % faster).
"""

import jax.numpy as jnp

from envs import rewards, scene
from envs.registry import register
from envs.sawyer import SawyerEnv

TARGET_RADIUS = 0.05
GOAL_HEIGHT = 0.3  # the goal site above the shelf body: shelf = task goal - (0, 0, 0.3)
FINGER_MARGIN = 0.001  # Meta-World's pads and claws touch from 1 mm away (their margin; MJX makes no margin contacts)

_CUBE_COL = scene.object_contact("2 0.1 0.002")
_VIS = f'{scene.VISUAL} rgba=".6 .45 .3 1"'
SHELF_BODIES = f"""
    <body name="obj" pos="0 0.6 0.02">
      <freejoint name="objjoint"/>
      <inertial pos="0 0 0" mass="0.01" diaginertia="100000 100000 100000"/>
      <geom name="objGeom" type="box" size="0.02 0.02 0.02" rgba="0 0 1 1" {_CUBE_COL}/>
      <geom name="objGeom_fingers" type="box" size="{0.02 + FINGER_MARGIN:g} {0.02 + FINGER_MARGIN:g} {0.02 + FINGER_MARGIN:g}"
            rgba="0 0 0 0" {_CUBE_COL}/>
    </body>
    <body name="shelf" pos="0 0.8 0">
      <geom name="shelf_board" type="box" pos="0 -0.015 0.24" size="0.1 0.095 0.01" rgba=".6 .45 .3 1"
            {scene.object_contact()}/>
      <geom type="box" pos="-0.11 0 0.32" size="0.01 0.1 0.32" {_VIS}/>
      <geom type="box" pos="0.11 0 0.32" size="0.01 0.1 0.32" {_VIS}/>
      <geom type="box" pos="0 0 0.65" size="0.12 0.1 0.01" {_VIS}/>
      <geom type="box" pos="0 -0.015 0.05" size="0.1 0.095 0.01" {_VIS}/>
      <geom type="box" pos="0 0.09 0.32" size="0.1 0.01 0.32" {_VIS}/>
      <geom type="box" pos="0 -0.008 0.021" size="0.1 0.088 0.021" {_VIS}/>
      <site name="goal" pos="0 0 {GOAL_HEIGHT}" size="0.02" rgba="0 0.8 0 1"/>
    </body>
"""


@register
class ShelfPlaceV3(SawyerEnv):
    name = "shelf-place-v3"
    rand_low = (-0.1, 0.5, 0.019, -0.1, 0.8, 0.299)
    rand_high = (0.1, 0.6, 0.021, 0.1, 0.9, 0.301)
    goal_low = (-0.1, 0.8, 0.299)
    goal_high = (0.1, 0.9, 0.301)
    min_object_goal_xy = 0.1  # Meta-World redraws while cube and goal are within 10 cm (never, in range)

    def scene_spec(self):
        pairs = (("table_top", "objGeom"),) + scene.finger_pairs("objGeom_fingers") + (("objGeom", "shelf_board"),)
        return scene.SceneSpec(name=self.name, bodies=SHELF_BODIES, pairs=pairs, cone="elliptic")

    def layout(self, rand_vec, settled_qpos):
        # The task vector's cube z is ignored: the cube keeps its settled height (and orientation).
        cube = self.qpos_address("objjoint")
        obj_init = jnp.array([rand_vec[0], rand_vec[1], settled_qpos[cube + 2]])
        qpos = settled_qpos.at[cube : cube + 3].set(obj_init)
        target = rand_vec[3:6]
        shelf = target - jnp.array([0.0, 0.0, GOAL_HEIGHT])
        return qpos, {"shelf": shelf}, {"target_pos": target, "obj_init_pos": obj_init}

    def object_pose(self, data):
        return self.body_and_geom_pose(data, "obj", "objGeom")

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        obj_to_target = jnp.linalg.norm(obj - target)
        tcp_to_obj = jnp.linalg.norm(obj - tcp)
        in_place = rewards.tolerance(obj_to_target, (0.0, TARGET_RADIUS), jnp.linalg.norm(obj_init - target))
        grasp = rewards.gripper_caging(
            action, obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.02, pad_success_thresh=0.05, object_reach_radius=0.01, xz_thresh=0.01, low_density=True,
        )
        reward = rewards.hamacher_product(grasp, in_place)
        # Below z 0.24 within 15 cm of the goal in x: in front of the goal (up to 15 cm) in_place is cut, the
        # more the lower and further out; behind the goal it is 0 (only the lift bonus reads the cut value).
        under = (0.0 < obj[2]) & (obj[2] < 0.24) & (target[0] - 0.15 < obj[0]) & (obj[0] < target[0] + 0.15)
        front = under & (target[1] - 3 * TARGET_RADIUS < obj[1]) & (obj[1] < target[1])
        z_scaling = (0.24 - obj[2]) / 0.24
        y_scaling = (obj[1] - (target[1] - 3 * TARGET_RADIUS)) / (3 * TARGET_RADIUS)
        bound_loss = rewards.hamacher_product(y_scaling, z_scaling)
        in_place = jnp.where(front, jnp.clip(in_place - bound_loss, 0.0, 1.0), in_place)
        in_place = jnp.where(under & (obj[1] > target[1]), 0.0, in_place)
        lifted = (tcp_to_obj < 0.025) & (obs[3] > 0) & (obj[2] - 0.01 > obj_init[2])
        reward = jnp.where(lifted, reward + 1.0 + 5.0 * in_place, reward)
        reward = jnp.where(obj_to_target < TARGET_RADIUS, 10.0, reward)
        return reward, (obj_to_target <= 0.07).astype(jnp.float32)
