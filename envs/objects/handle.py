"""The handle on its housing that the handle families share (docs/metaworld.md §2.13-2.14; docs/tasks.md for the
-side variants): its MJCF, contact pairs and the base that finds its sites' offsets from the housing."""

import functools

import jax.numpy as jnp
import mujoco
import numpy as np

from envs import rewards, scene
from envs.sawyer import SawyerEnv

# The housing (`box` -> `hdlprs`) is a fixture placed per task (its `body_pos`); the handle slides on it. The
# grip cylinder (r 2.2 cm, half-length 7 cm along x) is a capsule of the same radius and straight length
# for the fingers (MJX has no box-cylinder collision). The housing collides with the fingers as in
# Meta-World: each of its three convex hulls (Meta-World's meshes handle_press_col1/2/3: the two side walls
# and the block behind the lever's slot) is its bounding box here, which is exact but for the housing's
# rounded front-top edge (a quarter circle of r 12.5 cm on the side walls, ~2 cm on the centre block),
# where the box stands out. Measured in Meta-World (benchmarks/RESULTS.md §15): under the scripted
# policies only the claws/pads touch the lever box and the grip, but exploratory motion meets the
# housing too; before the hulls collided here a hand pushed into the housing went through it. Left out
# for their measured cost (RESULTS §15; with these boxes the handle step is 1.6-1.8x slower on the CPU than
# without the housing): the hulls' exact meshes (box-mesh pairs: 3.3x slower again), Meta-World's
# elliptic cone and condim 4 (3.2x slower again; under the pyramidal cone a finger sinks ~1 cm deeper
# into the grip than Meta-World's under large action noise), the hand's mesh against the hulls and the
# fingers against the table.
# Meta-World's `hdlprs_col` class: friction 1/0.005/0.0001, solref (0.01, 1), solimp (0.99, 0.99, 0.01).
_COL = scene.object_contact()
# Meta-World's three housing hulls (meshes handle_press_col1/2/3) by their bounds (m) in the `hdlprs` frame (= the
# `box` body's frame), read from its compiled model to 0.1 mm: (low corner, high corner).
HOUSING_HULL_BOUNDS = {
    "hdlprs_col1": ((0.0343, -0.11, 0.0), (0.0863, 0.11, 0.2197)),  # the +x side wall
    "hdlprs_col2": ((-0.0867, -0.11, 0.0), (-0.0347, 0.11, 0.2197)),  # the -x side wall
    "hdlprs_col3": ((-0.0352, -0.0546, 0.0), (0.0347, 0.11, 0.2197)),  # the block behind the lever's slot
}
_HOUSING = "".join(
    f'<geom name="{name}" type="box" pos="{" ".join(f"{(a + b) / 2:.5f}" for a, b in zip(lo, hi))}" '
    f'size="{" ".join(f"{(b - a) / 2:.5f}" for a, b in zip(lo, hi))}" rgba="0.3 0.3 0.3 0" {_COL}/>'
    for name, (lo, hi) in HOUSING_HULL_BOUNDS.items()
)
_HANDLE_BODY = f"""
      <geom type="box" pos="0 0.006 0.104" size="0.06 0.09 0.1" rgba="0.3 0.3 0.3 1" contype="0" conaffinity="0"/>
      <site name="goalPress" pos="0 -0.216 0.075" size="0.005"/>
      <site name="goalPull" pos="0 -0.216 0.172" size="0.005"/>
      <body name="hdlprs">
        {_HOUSING}
        <body name="handle_link" pos="0 -0.05 0.15">
          <inertial pos="0 -0.1235 0" quat="0.499834 0.499834 -0.500166 0.500166" mass="0.002"
                    diaginertia="7.58316651e-06 5.76983349e-06 2.136e-06"/>
          <joint name="handle_slide" type="slide" axis="0 0 1" range="-0.1 0" damping="30" armature="0.001"/>
          <geom name="handle_lever" type="box" pos="0 -0.081 0" size="0.032 0.075 0.011" rgba="0.1 0.1 0.1 1" {_COL}/>
          <geom name="handle_grip" type="capsule" pos="0 -0.166 0" quat="0.707107 0 0.707107 0" size="0.022 0.07"
                rgba="0.8 0.1 0.1 1" {_COL}/>
          <site name="handleStart" pos="0 -0.166 0.022" size="0.005"/>
          <site name="handleRight" pos="0.05 -0.166 0.014" size="0.005"/>
          <site name="handleCenter" pos="0 -0.12 0" size="0.01"/>
        </body>
      </body>
"""
HANDLE_BODIES = f'<body name="box" pos="0 0.88 0">{_HANDLE_BODY}</body>'  # sawyer_handle_press.xml
# sawyer_handle_press_sideways.xml: the housing turned 1.57 rad about z, the handle pointing along +x.
SIDEWAYS_HANDLE_BODIES = f'<body name="box" pos="-0.4 0.6 0" euler="0 0 1.57">{_HANDLE_BODY}</body>'
HANDLE_PAIRS = scene.finger_pairs("handle_lever", "handle_grip", *HOUSING_HULL_BOUNDS)


class HandleEnv(SawyerEnv):
    """Scene of the handle families (`sideways` picks the turned housing) and their sites' offsets."""

    sideways = False
    cone, condim = "pyramidal", 3

    def scene_spec(self):
        bodies = SIDEWAYS_HANDLE_BODIES if self.sideways else HANDLE_BODIES
        return scene.SceneSpec(name=self.name, bodies=bodies, pairs=HANDLE_PAIRS, cone=self.cone, condim=self.condim)

    @functools.lru_cache(maxsize=None)
    def _site_offset(self, site: str, q: float) -> np.ndarray:
        model = scene.compiled(self.mj_model)
        data = mujoco.MjData(model)
        data.qpos[self.qpos_address("handle_slide")] = q
        mujoco.mj_kinematics(model, data)
        return data.site_xpos[self.mj_model.site(site).id] - data.xpos[self.mj_model.body("box").id]

    def site_offset(self, site: str, q: float) -> jnp.ndarray:
        """(3,) world offset of `site` from the housing's origin with the handle at q (host constant)."""
        return jnp.asarray(self._site_offset(site, float(q)), jnp.float32)


PRESS_START_Q = -0.001  # handle-press(-side)'s reset: the handle just below its top
PRESS_TARGET_RADIUS = 0.02
PRESS_HANDLE_RADIUS = 0.02


class HandlePressEnv(HandleEnv):
    """handle-press and handle-press-side: push the handle down until site handleStart is within 2 cm (z) of goalPress.

    Reset: housing <- the task vector; q <- -0.001 (with a forward pass); target = goalPress;
    `_handle_init_pos` = handleStart then. Observed: handleStart, zero quaternion.
    """

    def layout(self, rand_vec, settled_qpos):
        qpos = settled_qpos.at[self.qpos_address("handle_slide")].set(PRESS_START_Q)
        episode = {
            "target_pos": rand_vec + self.site_offset("goalPress", PRESS_START_Q),
            "obj_init_pos": rand_vec,  # the housing (Meta-World's obj_init_pos)
            "_handle_init_pos": rand_vec + self.site_offset("handleStart", PRESS_START_Q),  # Meta-World's name
        }
        return qpos, {"box": rand_vec}, episode

    def object_pose(self, data):
        return data.site_xpos[self.mj_model.site("handleStart").id], jnp.zeros(4)

    reference_episode_keys = ("_handle_init_pos",)

    def reward(self, obs, action, live, episode):
        obj, tcp, target = obs[4:7], live["tcp"], episode["target_pos"]
        handle_init = episode["_handle_init_pos"]
        target_to_obj = jnp.abs(obj[2] - target[2])
        in_place = rewards.tolerance(
            target_to_obj, (0.0, PRESS_TARGET_RADIUS), jnp.abs(jnp.abs(handle_init[2] - target[2]) - PRESS_TARGET_RADIUS)
        )
        reach = rewards.tolerance(
            jnp.linalg.norm(obj - tcp),
            (0.0, PRESS_HANDLE_RADIUS),
            jnp.abs(jnp.linalg.norm(handle_init - episode["init_tcp"]) - PRESS_HANDLE_RADIUS),
        )
        pressed = target_to_obj <= PRESS_TARGET_RADIUS
        reward = jnp.where(pressed, 10.0, 10.0 * rewards.hamacher_product(reach, in_place))
        return reward, pressed.astype(jnp.float32)
