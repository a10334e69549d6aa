"""button-press-v3 (docs/metaworld.md §2.17): push the button (facing the robot) in past its soft -0.06 limit."""

import jax.numpy as jnp

from envs import rewards
from envs.objects.button import BUTTON_START, HOLE, ButtonEnv
from envs.registry import register


@register
class ButtonPressV3(ButtonEnv):
    name = "button-press-v3"
    rand_low = (-0.1, 0.85, 0.115)
    rand_high = (0.1, 0.9, 0.115)
    goal_low = (-0.5, 0.40, 0.05)  # Meta-World's goal_space is the hand box
    goal_high = (0.5, 1.0, 0.5)
    hand_init_pos = (0.0, 0.4, 0.2)

    def reward(self, obs, action, live, episode):
        obj, tcp, target = obs[4:7], live["tcp"], episode["target_pos"]
        tcp_to_obj = jnp.linalg.norm(obj - tcp)
        obj_to_target = jnp.abs(target[1] - obj[1])
        near = rewards.tolerance(tcp_to_obj, (0.0, 0.05), jnp.linalg.norm(obj - episode["init_tcp"]))
        pressed = rewards.tolerance(obj_to_target, (0.0, 0.005), abs(HOLE[1] - BUTTON_START[1]))
        reward = 2.0 * rewards.hamacher_product(jnp.maximum(obs[3], 0.0), near)
        reward = jnp.where(tcp_to_obj <= 0.05, reward + 8.0 * pressed, reward)
        return reward, (obj_to_target <= 0.02).astype(jnp.float32)
