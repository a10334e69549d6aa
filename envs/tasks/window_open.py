"""window-open-v3 (docs/metaworld.md §2.9): slide the window pane open (+x) until its handle is within 5 cm of the goal."""

import jax.numpy as jnp

from envs import rewards
from envs.objects.window import HANDLE_OPEN_START, WindowEnv
from envs.registry import register

TARGET_RADIUS = 0.05


@register
class WindowOpenV3(WindowEnv):
    name = "window-open-v3"
    rand_low = (-0.1, 0.7, 0.16)
    rand_high = (0.1, 0.9, 0.16)

    def layout(self, rand_vec, settled_qpos):
        qpos = settled_qpos.at[self.qpos_address("window_slide")].set(0.0)  # closed
        episode = {"target_pos": rand_vec + jnp.array([0.2, 0.0, 0.0]), "obj_init_pos": rand_vec}
        return qpos, {"window": rand_vec}, episode

    def object_pose(self, data):
        return data.site_xpos[self.mj_model.site("handleOpenStart").id], jnp.zeros(4)

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        target_to_obj = jnp.abs(obj[0] - target[0])
        margin = jnp.abs(jnp.abs(obj_init[0] - target[0]) - TARGET_RADIUS)  # from the window, not the handle
        in_place = rewards.tolerance(target_to_obj, (0.0, TARGET_RADIUS), margin)
        handle_init = obj_init + jnp.array(HANDLE_OPEN_START)
        reach = rewards.tolerance(
            jnp.linalg.norm(obj - tcp), (0.0, 0.02), jnp.abs(jnp.linalg.norm(handle_init - episode["init_tcp"]) - 0.02)
        )
        reward = 10.0 * rewards.hamacher_product(reach, in_place)
        return reward, (target_to_obj <= TARGET_RADIUS).astype(jnp.float32)
