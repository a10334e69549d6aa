"""drawer-open-v3 (docs/metaworld.md §2.5): pull the drawer fully open (to its soft -0.16 limit) by its handle."""

import jax.numpy as jnp

from envs import rewards
from envs.objects.drawer import DrawerEnv
from envs.registry import register

MAX_DIST = 0.2  # Meta-World's maxDist: the target is 0.2 in front of the closed handle point


@register
class DrawerOpenV3(DrawerEnv):
    name = "drawer-open-v3"

    def layout(self, rand_vec, settled_qpos):
        qpos = settled_qpos.at[self.qpos_address("goal_slidey")].set(0.0)  # closed
        episode = {"target_pos": rand_vec + jnp.array([0.0, -0.16 - MAX_DIST, 0.09]), "obj_init_pos": rand_vec}
        return qpos, {"drawer": rand_vec}, episode

    def object_pose(self, data):
        body = self.mj_model.body("drawer_link").id
        return data.xpos[body] + jnp.array([0.0, -0.16, 0.0]), data.xquat[body]

    def reward(self, obs, action, live, episode):
        hand, handle, target = obs[0:3], obs[4:7], episode["target_pos"]
        handle_error = jnp.linalg.norm(handle - target)
        opening = rewards.tolerance(handle_error, (0.0, 0.02), MAX_DIST)
        handle_init = target + jnp.array([0.0, MAX_DIST, 0.0])
        scale = jnp.array([3.0, 3.0, 1.0])
        caging = rewards.tolerance(
            jnp.linalg.norm((handle - hand) * scale), (0.0, 0.01),
            jnp.linalg.norm((handle_init - episode["init_tcp"]) * scale),
        )
        return 5.0 * (caging + opening), (handle_error <= 0.03).astype(jnp.float32)
