"""button-press-topdown-v3 (docs/metaworld.md §2.7): press the upward-facing button down past its soft -0.06 limit."""

import jax.numpy as jnp
import numpy as np

from envs import rewards, scene
from envs.objects.button import BUTTON_BODY, BUTTON_START, HOLE
from envs.sawyer import SawyerEnv
from envs.registry import register

BOX_QUAT = (0.707388, -0.706825, 0.0, 0.0)  # Meta-World's euler="-1.57 0 0": the button faces up


def _rotate(quat, v):
    w, x, y, z = quat / np.linalg.norm(quat)
    mat = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
    return mat @ np.asarray(v)


HOLE_OFFSET = _rotate(np.array(BOX_QUAT), HOLE)  # world offset of site `hole` from the box, ~(0, 0, 0.1)
START_OFFSET = _rotate(np.array(BOX_QUAT), BUTTON_START)


@register
class ButtonPressTopdownV3(SawyerEnv):
    name = "button-press-topdown-v3"
    rand_low = (-0.1, 0.8, 0.115)
    rand_high = (0.1, 0.9, 0.115)
    goal_low = (-0.5, 0.40, 0.05)  # Meta-World's goal_space is the hand box
    goal_high = (0.5, 1.0, 0.5)
    hand_init_pos = (0.0, 0.4, 0.2)

    def scene_spec(self):
        quat = " ".join(str(v) for v in BOX_QUAT)
        bodies = f'<body name="box" pos="0 0.85 0.12" quat="{quat}">{BUTTON_BODY}</body>'
        return scene.SceneSpec(name=self.name, bodies=bodies, pairs=scene.finger_pairs("button_cap"))

    def layout(self, rand_vec, settled_qpos):
        # Meta-World leaves the button where the settle left it (pushed by its spring ~0.5 mm into the limit).
        qpos = settled_qpos
        episode = {"target_pos": rand_vec + jnp.asarray(HOLE_OFFSET, jnp.float32), "obj_init_pos": rand_vec}
        return qpos, {"box": rand_vec}, episode

    def object_pose(self, data):
        body = self.mj_model.body("button").id
        return data.xpos[body] + jnp.array([0.0, 0.0, 0.193]), data.xquat[body]

    def reward(self, obs, action, live, episode):
        obj, tcp, target = obs[4:7], live["tcp"], episode["target_pos"]
        tcp_to_obj = jnp.linalg.norm(obj - tcp)
        obj_to_target = jnp.abs(target[2] - obj[2])
        near = rewards.tolerance(tcp_to_obj, (0.0, 0.01), jnp.linalg.norm(obj - episode["init_tcp"]))
        pressed = rewards.tolerance(obj_to_target, (0.0, 0.005), float(abs(HOLE_OFFSET[2] - START_OFFSET[2])))
        reward = 5.0 * rewards.hamacher_product(1.0 - obs[3], near)
        reward = jnp.where(tcp_to_obj <= 0.03, reward + 5.0 * pressed, reward)
        return reward, (obj_to_target <= 0.024).astype(jnp.float32)
