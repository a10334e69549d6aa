"""window-close-v3 (docs/metaworld.md §2.10): slide the open window pane shut (-x) until its handle is within 5 cm of the goal."""

import jax.numpy as jnp

from envs import rewards
from envs.objects.window import HANDLE_CLOSE_START, PANE_TRAVEL, WindowEnv
from envs.registry import register

TARGET_RADIUS = 0.05
HANDLE_RADIUS = 0.02
# `window_handle_pos_init`: handleCloseStart with the pane open, window + (0.21, -0.095, 0).
HANDLE_INIT_OFFSET = (HANDLE_CLOSE_START[0] + PANE_TRAVEL, HANDLE_CLOSE_START[1], HANDLE_CLOSE_START[2])


@register
class WindowCloseV3(WindowEnv):
    name = "window-close-v3"
    rand_low = (0.0, 0.75, 0.2)
    rand_high = (0.0, 0.9, 0.2)

    def layout(self, rand_vec, settled_qpos):
        # Closed here, for the reset observation; `reset` then opens the pane (see there).
        qpos = settled_qpos.at[self.qpos_address("window_slide")].set(0.0)
        episode = {"target_pos": rand_vec, "obj_init_pos": rand_vec}
        return qpos, {"window": rand_vec}, episode

    def reset(self, rng, task):
        """Meta-World opens the pane (q <- 0.2) after its last forward pass: the reset observation (and so the
        first step's previous-frame slots) shows the handle of the closed pane, window.x + 0.01; physics
        starts from the open pane (every step begins with a full forward pass)."""
        state = super().reset(rng, task)
        qpos = state.data.qpos.at[self.qpos_address("window_slide")].set(PANE_TRAVEL)
        return state.replace(data=state.data.replace(qpos=qpos))

    def object_pose(self, data):
        return data.site_xpos[self.mj_model.site("handleCloseStart").id], jnp.zeros(4)

    def reward(self, obs, action, live, episode):
        obj, tcp, target = obs[4:7], live["tcp"], episode["target_pos"]
        handle_init = episode["obj_init_pos"] + jnp.array(HANDLE_INIT_OFFSET)
        target_to_obj = jnp.abs(obj[0] - target[0])
        margin = jnp.abs(jnp.abs(handle_init[0] - target[0]) - TARGET_RADIUS)
        in_place = rewards.tolerance(target_to_obj, (0.0, TARGET_RADIUS), margin)
        reach = rewards.tolerance(
            jnp.linalg.norm(obj - tcp),
            (0.0, HANDLE_RADIUS),
            jnp.abs(jnp.linalg.norm(handle_init - episode["init_tcp"]) - HANDLE_RADIUS),
            sigmoid="gaussian",
        )
        reward = 10.0 * rewards.hamacher_product(reach, in_place)
        return reward, (target_to_obj <= TARGET_RADIUS).astype(jnp.float32)
