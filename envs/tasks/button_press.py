"""button-press-v3 (docs/metaworld.md §2.17): push the button (facing the robot) in past its soft -0.06 limit."""

import jax.numpy as jnp

from envs import rewards, scene
from envs.objects.button import BUTTON_BODY, BUTTON_START, HOLE
from envs.sawyer import SawyerEnv
from envs.registry import register


@register
class ButtonPressV3(SawyerEnv):
    name = "button-press-v3"
    rand_low = (-0.1, 0.85, 0.115)
    rand_high = (0.1, 0.9, 0.115)
    goal_low = (-0.5, 0.40, 0.05)  # Meta-World's goal_space is the hand box
    goal_high = (0.5, 1.0, 0.5)
    hand_init_pos = (0.0, 0.4, 0.2)

    def scene_spec(self):
        bodies = f'<body name="box" pos="0 0.9 0.12">{BUTTON_BODY}</body>'
        return scene.SceneSpec(name=self.name, bodies=bodies, pairs=scene.finger_pairs("button_cap"))

    def layout(self, rand_vec, settled_qpos):
        qpos = settled_qpos.at[self.qpos_address("btnbox_joint")].set(0.0)  # the slide: q < 0 pushes in
        episode = {"target_pos": rand_vec + jnp.array(HOLE), "obj_init_pos": rand_vec}
        return qpos, {"box": rand_vec}, episode

    def object_pose(self, data):
        body = self.mj_model.body("button").id
        return data.xpos[body] + jnp.array([0.0, -0.193, 0.0]), data.xquat[body]

    def reward(self, obs, action, live, episode):
        obj, tcp, target = obs[4:7], live["tcp"], episode["target_pos"]
        tcp_to_obj = jnp.linalg.norm(obj - tcp)
        obj_to_target = jnp.abs(target[1] - obj[1])
        near = rewards.tolerance(tcp_to_obj, (0.0, 0.05), jnp.linalg.norm(obj - episode["init_tcp"]))
        pressed = rewards.tolerance(obj_to_target, (0.0, 0.005), abs(HOLE[1] - BUTTON_START[1]))
        reward = 2.0 * rewards.hamacher_product(jnp.maximum(obs[3], 0.0), near)
        reward = jnp.where(tcp_to_obj <= 0.05, reward + 8.0 * pressed, reward)
        return reward, (obj_to_target <= 0.02).astype(jnp.float32)
