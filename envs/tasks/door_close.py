"""door-close-v3 (docs/tasks.md): push the open door shut (handle within 8 cm of the goal)."""

import jax.numpy as jnp

from envs import rewards, scene
from envs.objects.door import DOOR_BODIES, DoorEnv
from envs.registry import register

TARGET_RADIUS = 0.05


@register
class DoorCloseV3(DoorEnv):
    name = "door-close-v3"
    goal_low = (0.2, 0.65, 0.1499)
    goal_high = (0.3, 0.75, 0.1501)
    hand_init_pos = (-0.5, 0.6, 0.2)

    def scene_spec(self):
        # Measured in Meta-World under the scripted policy: the hand's collision mesh pushes the door panel
        # (the fingers touch the handle post on < 1 % of steps), and the panel, opened to -pi/2, starts inside
        # the frame's hinge-side wall and is pushed out of it to about -1.30 in the first 30 steps.
        pairs = (("hand_box", "door_panel"), ("door_frame_side", "door_panel"))
        return scene.SceneSpec(name=self.name, bodies=DOOR_BODIES, pairs=pairs)

    def layout(self, rand_vec, settled_qpos):
        qpos = settled_qpos.at[self.qpos_address("doorjoint")].set(-1.5708)  # held open
        episode = {"target_pos": rand_vec + jnp.array([0.2, -0.2, 0.0]), "obj_init_pos": rand_vec}
        return qpos, {"door": rand_vec}, episode

    def reward(self, obs, action, live, episode):
        obj, tcp, target = obs[4:7], live["tcp"], episode["target_pos"]
        obj_to_target = jnp.linalg.norm(obj - target)
        in_place = rewards.tolerance(
            obj_to_target, (0.0, TARGET_RADIUS), jnp.linalg.norm(episode["obj_init_pos"] - target), sigmoid="gaussian"
        )
        hand_margin = jnp.linalg.norm(episode["hand_init_pos"] - obj) + 0.1
        hand_in_place = rewards.tolerance(
            jnp.linalg.norm(tcp - target), (0.0, 0.25 * TARGET_RADIUS), hand_margin, sigmoid="gaussian"
        )
        reward = jnp.where(obj_to_target < TARGET_RADIUS, 10.0, 3.0 * hand_in_place + 6.0 * in_place)
        return reward, (obj_to_target <= 0.08).astype(jnp.float32)
