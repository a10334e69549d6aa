"""button-press-wall-v3 (docs/tasks.md): push the button (facing the robot) in, reaching over a wall in front of it."""

import jax.numpy as jnp

from envs import rewards
from envs.objects.button import BUTTON_START, HOLE, ButtonEnv
from envs.objects.wall import WALL_PAIRS, button_wall
from envs.registry import register


@register
class ButtonPressWallV3(ButtonEnv):
    name = "button-press-wall-v3"
    rand_low = (-0.05, 0.85, 0.1149)
    rand_high = (0.05, 0.9, 0.1151)
    goal_low = (-0.5, 0.40, 0.05)  # Meta-World's goal_space is the hand box
    goal_high = (0.5, 1.0, 0.5)
    hand_init_pos = (0.0, 0.4, 0.2)
    extra_bodies = button_wall(0.6)
    # Meta-World's expert lands the fingers on the wall's top when the button is near (task 5 of MT1 seed 0,
    # the box at y 0.85: its one failure of 20, the claw and pad on the wall for ~500 steps).
    extra_pairs = WALL_PAIRS

    def reward(self, obs, action, live, episode):
        obj, tcp, target = obs[4:7], live["tcp"], episode["target_pos"]
        tcp_to_obj = jnp.linalg.norm(obj - tcp)
        obj_to_target = jnp.abs(target[1] - obj[1])
        near = rewards.tolerance(tcp_to_obj, (0.0, 0.01), jnp.linalg.norm(obj - episode["init_tcp"]))
        pressed = rewards.tolerance(obj_to_target, (0.0, 0.005), abs(HOLE[1] - BUTTON_START[1]))
        far = 2.0 * rewards.hamacher_product((1.0 - obs[3]) / 2.0, near)
        close = 2.0 + 2.0 * (1.0 + obs[3]) + 4.0 * pressed**2
        reward = jnp.where(tcp_to_obj > 0.07, far, close)
        return reward, (obj_to_target <= 0.03).astype(jnp.float32)
