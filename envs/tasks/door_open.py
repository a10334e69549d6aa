"""door-open-v3 (docs/metaworld.md §2.4): swing the door open (handle x within 8 cm of the goal) by hooking its handle."""

import jax.numpy as jnp
import numpy as np

from envs import rewards, scene
from envs.objects.door import DOOR_BODIES, DoorEnv
from envs.registry import register


@register
class DoorOpenV3(DoorEnv):
    name = "door-open-v3"
    goal_low = (-0.3, 0.4, 0.1499)
    goal_high = (-0.2, 0.5, 0.1501)

    def scene_spec(self):
        return scene.SceneSpec(
            name=self.name,
            bodies=DOOR_BODIES,
            pairs=scene.finger_pairs("handle_post", "handle_grip", "handle_knob"),
        )

    def layout(self, rand_vec, settled_qpos):
        qpos = settled_qpos.at[self.qpos_address("doorjoint")].set(0.0)  # closed
        episode = {"target_pos": rand_vec + jnp.array([-0.3, -0.45, 0.0]), "obj_init_pos": rand_vec}
        return qpos, {"door": rand_vec}, episode

    def reward(self, obs, action, live, episode):
        theta = live["qpos"][self.qpos_address("doorjoint")]  # the hinge: opening is negative
        grab = (jnp.clip(action[3], -1.0, 1.0) + 1.0) / 2.0
        hand, door = obs[0:3], obs[4:7] + jnp.array([-0.05, 0.0, 0.0])
        radius = jnp.linalg.norm(hand[:2] - door[:2])
        floor = jnp.where(radius <= 0.12, 0.0, 0.04 * jnp.log(jnp.maximum(radius - 0.12, 1e-12)) + 0.4)
        above = jnp.where(
            hand[2] >= floor, 1.0, rewards.tolerance(floor - hand[2], (0.0, 0.01), floor / 2.0)
        )
        in_place = rewards.tolerance(jnp.linalg.norm(hand - door - jnp.array([0.05, 0.03, -0.01])), (0.0, 0.06), 0.5)
        ready = rewards.hamacher_product(above, in_place)
        opened = 0.2 * (theta < -np.pi / 90.0) + 0.8 * rewards.tolerance(
            np.pi / 2.0 + np.pi / 6.0 + theta, (0.0, 0.5), np.pi / 3.0
        )
        reward = 2.0 * rewards.hamacher_product(ready, grab) + 8.0 * opened
        success = jnp.abs(obs[4] - episode["target_pos"][0]) <= 0.08
        return jnp.where(success, 10.0, reward), success.astype(jnp.float32)
