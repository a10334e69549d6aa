"""button-press-topdown-wall-v3 (docs/tasks.md): press the upward-facing button down, with a wall in front of it."""

import jax.numpy as jnp

from envs import rewards
from envs.objects.button import TOPDOWN_HOLE_OFFSET, TOPDOWN_START_OFFSET, ButtonTopdownEnv
from envs.objects.wall import WALL_PAIRS, button_wall
from envs.registry import register


@register
class ButtonPressTopdownWallV3(ButtonTopdownEnv):
    name = "button-press-topdown-wall-v3"
    rand_low = (-0.1, 0.8, 0.115)
    rand_high = (0.1, 0.9, 0.115)
    goal_low = (-0.5, 0.40, 0.05)  # Meta-World's goal_space is the hand box
    goal_high = (0.5, 1.0, 0.5)
    hand_init_pos = (0.0, 0.4, 0.2)
    extra_bodies = button_wall(0.7)
    extra_pairs = WALL_PAIRS

    def reward(self, obs, action, live, episode):
        obj, tcp, target = obs[4:7], live["tcp"], episode["target_pos"]
        tcp_to_obj = jnp.linalg.norm(obj - tcp)
        obj_to_target = jnp.abs(target[2] - obj[2])
        near = rewards.tolerance(tcp_to_obj, (0.0, 0.01), jnp.linalg.norm(obj - episode["init_tcp"]))
        pressed = rewards.tolerance(obj_to_target, (0.0, 0.005), float(abs(TOPDOWN_HOLE_OFFSET[2] - TOPDOWN_START_OFFSET[2])))
        # Unlike button-press-topdown (1 - obs[3]), an *open* gripper is rewarded here.
        reward = 5.0 * rewards.hamacher_product(jnp.maximum(obs[3], 0.0), near)
        reward = jnp.where(tcp_to_obj <= 0.03, reward + 5.0 * pressed, reward)
        return reward, (obj_to_target <= 0.024).astype(jnp.float32)
