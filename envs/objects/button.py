"""The spring-loaded button in its box that the button-press families share (docs/metaworld.md §2.7, §2.17;
docs/tasks.md for the -wall variants): its MJCF, sites, and the bases that place and observe it."""

import jax.numpy as jnp
import numpy as np

from envs import scene
from envs.sawyer import SawyerEnv

BUTTON_START = (0.0, -0.1935, 0.0)  # site `buttonStart` on `box`
HOLE = (0.0, -0.1, 0.0)  # site `hole` on `box`

# The box (`box`) is a fixture placed per task (its `body_pos`); its housing is visual (the hand stays in
# front of it). The fingers touch only the button's cap, a disc (r 4.3 cm, 1.1 cm half-thick along y)
# modelled as a box with the same flat face (MJX has no box-cylinder collision; a capsule would bulge
# 4.3 cm out of the face): exact where the fingers press, near the button's axis. The button is on a
# spring (stiffness 0.5 about q = 0.5) that keeps it pressed against its outer limit.
BUTTON_BODY = f"""
      <body name="buttonbox">
        <inertial pos="0 0.012 0" quat="0.707107 0 0 0.707107" mass="11.241216" diaginertia="0.112591 0.095289 0.095272"/>
        <geom type="box" pos="0 0.012 0.072" size="0.12 0.102 0.048" rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0 0.012 -0.072" size="0.12 0.102 0.048" rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="-0.073 0.012 0" size="0.047 0.102 0.024" rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
        <geom type="box" pos="0.073 0.012 0" size="0.047 0.102 0.024" rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
        <body name="button">
          <inertial pos="0 -0.1935 0" mass="0.01" diaginertia="0.001 0.001 0.001"/>
          <joint name="btnbox_joint" type="slide" axis="0 -1 0" range="-0.06 0" damping="1" stiffness="0.5"
                 springref="0.5"/>
          <geom type="cylinder" pos="0 -0.128 0" quat="0.707388 0.706825 0 0" size="0.021 0.039"
                rgba="0.1 0.1 0.1 1" contype="0" conaffinity="0"/>
          <geom name="button_cap" type="box" pos="0 -0.183 0" size="0.043 0.011 0.043" rgba="0.8 0.1 0.1 1"
                {scene.object_contact()}/>
        </body>
      </body>
"""


def _rotate(quat, v):
    w, x, y, z = quat / np.linalg.norm(quat)
    mat = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
    return mat @ np.asarray(v)


TOPDOWN_QUAT = (0.707388, -0.706825, 0.0, 0.0)  # Meta-World's euler="-1.57 0 0": the button faces up
TOPDOWN_HOLE_OFFSET = _rotate(np.array(TOPDOWN_QUAT), HOLE)  # world offset of site `hole` from the box, ~(0, 0, 0.1)
TOPDOWN_START_OFFSET = _rotate(np.array(TOPDOWN_QUAT), BUTTON_START)


class ButtonEnv(SawyerEnv):
    """The button facing the robot (button-press, button-press-wall): box placed at the task vector, q <- 0.

    `extra_bodies` (MJCF) adds static bodies to the scene (a wall), `extra_pairs` their contact pairs.
    """

    extra_bodies = ""
    extra_pairs: tuple[tuple[str, str], ...] = ()

    def scene_spec(self):
        bodies = f'<body name="box" pos="0 0.9 0.12">{BUTTON_BODY}</body>{self.extra_bodies}'
        return scene.SceneSpec(name=self.name, bodies=bodies, pairs=scene.finger_pairs("button_cap") + self.extra_pairs)

    def layout(self, rand_vec, settled_qpos):
        qpos = settled_qpos.at[self.qpos_address("btnbox_joint")].set(0.0)  # the slide: q < 0 pushes in
        episode = {"target_pos": rand_vec + jnp.array(HOLE), "obj_init_pos": rand_vec}
        return qpos, {"box": rand_vec}, episode

    def object_pose(self, data):
        body = self.mj_model.body("button").id
        return data.xpos[body] + jnp.array([0.0, -0.193, 0.0]), data.xquat[body]


class ButtonTopdownEnv(SawyerEnv):
    """The button facing up (button-press-topdown(-wall)): box placed at the task vector, q as the settle left it.

    `extra_bodies` (MJCF) adds static bodies to the scene (a wall), `extra_pairs` their contact pairs.
    """

    extra_bodies = ""
    extra_pairs: tuple[tuple[str, str], ...] = ()

    def scene_spec(self):
        quat = " ".join(str(v) for v in TOPDOWN_QUAT)
        bodies = f'<body name="box" pos="0 0.85 0.12" quat="{quat}">{BUTTON_BODY}</body>{self.extra_bodies}'
        return scene.SceneSpec(name=self.name, bodies=bodies, pairs=scene.finger_pairs("button_cap") + self.extra_pairs)

    def layout(self, rand_vec, settled_qpos):
        # Meta-World leaves the button where the settle left it (pushed by its spring ~0.5 mm into the limit).
        episode = {"target_pos": rand_vec + jnp.asarray(TOPDOWN_HOLE_OFFSET, jnp.float32), "obj_init_pos": rand_vec}
        return settled_qpos, {"box": rand_vec}, episode

    def object_pose(self, data):
        body = self.mj_model.body("button").id
        return data.xpos[body] + jnp.array([0.0, 0.0, 0.193]), data.xquat[body]
