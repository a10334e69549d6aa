"""drawer-close-v3 (docs/metaworld.md §2.6): push the pulled-out drawer shut (handle point within 6.5 cm of closed)."""

import jax.numpy as jnp

from envs import rewards
from envs.objects.drawer import DrawerEnv
from envs.registry import register

TARGET_RADIUS = 0.05  # the base class's; drawer-close's own 0.04 is unused by Meta-World


@register
class DrawerCloseV3(DrawerEnv):
    name = "drawer-close-v3"

    def layout(self, rand_vec, settled_qpos):
        # The drawer's slide along y: 0 closed, -0.16 fully open.
        qpos = settled_qpos.at[self.qpos_address("goal_slidey")].set(-0.15)  # pulled out
        drawer_link = rand_vec + jnp.array([0.0, -0.01, 0.09])
        obj_init = drawer_link + jnp.array([0.0, -0.16 - 0.15, 0.05])  # the observed point at q = -0.15
        episode = {"target_pos": rand_vec + jnp.array([0.0, -0.16, 0.09]), "obj_init_pos": obj_init}
        return qpos, {"drawer": rand_vec}, episode

    def object_pose(self, data):
        return data.xpos[self.mj_model.body("drawer_link").id] + jnp.array([0.0, -0.16, 0.05]), jnp.zeros(4)

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        target_to_obj = jnp.linalg.norm(obj - target)
        target_to_obj_init = jnp.linalg.norm(obj_init - target)
        in_place = rewards.tolerance(target_to_obj, (0.0, TARGET_RADIUS), jnp.abs(target_to_obj_init - TARGET_RADIUS))
        reach_radius = 0.005
        tcp_to_obj_init = jnp.linalg.norm(obj_init - episode["init_tcp"])
        reach = rewards.tolerance(
            jnp.linalg.norm(obj - tcp), (0.0, reach_radius), jnp.abs(tcp_to_obj_init - reach_radius), sigmoid="gaussian"
        )
        reach = rewards.hamacher_product(reach, jnp.clip(action[3], 0.0, 1.0))
        closed = target_to_obj <= TARGET_RADIUS + 0.015
        reward = 10.0 * jnp.where(closed, 1.0, rewards.hamacher_product(reach, in_place))
        return reward, closed.astype(jnp.float32)
