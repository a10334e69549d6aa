"""coffee-button-v3 (`SawyerCoffeeButtonEnvV3`, sawyer_coffee.xml; docs/tasks.md): push the coffee machine's
button 2 cm in (of its 3 cm travel).

The machine (envs/objects/coffee.py) stands at the task vector with its button; Meta-World's free mug under
the spout is touched by nothing but the table, so it stands there fixed to the machine. Contacts (measured in
Meta-World under the expert): the hand and the left finger press the button, and the left finger meets the
front of the button housing's lower box, which stops the hand; so the hand box and the fingers pair with
the button, the fingers with that box. The gripper also collides with the machine's block (a learned policy
could otherwise pass through it); the rest of the housing is visual (the button's 3 cm travel and the lower
box stop the fingers in front of it).
"""

import jax.numpy as jnp

from envs import rewards, scene
from envs.objects.coffee import BUTTON_START, BUTTON_TRAVEL, MACHINE_BLOCK_PAIRS, machine_body
from envs.registry import register
from envs.sawyer import SawyerEnv

PRESS_RADIUS = 0.05  # Meta-World: the press reward counts while ||button - tcp|| <= 0.05
SUCCESS_DEPTH = 0.02  # success: |target.y - button.y| <= 0.02, i.e. pressed >= 1 cm


@register
class CoffeeButtonV3(SawyerEnv):
    name = "coffee-button-v3"
    rand_low = (-0.1, 0.8, -0.001)  # the machine
    rand_high = (0.1, 0.9, 0.001)
    # Meta-World's goal_space: the machine's range + (-/+0.001, -0.22 + max_dist, 0.299/0.301)
    goal_low = (-0.101, 0.61, 0.298)
    goal_high = (0.101, 0.71, 0.302)
    hand_init_pos = (0.0, 0.4, 0.2)

    def scene_spec(self):
        pairs = (("hand_box", "coffee_button"),) + scene.finger_pairs("coffee_button", "button_housing") + MACHINE_BLOCK_PAIRS
        return scene.SceneSpec(name=self.name, bodies=machine_body(button=True, static_mug=True), pairs=pairs)

    def layout(self, rand_vec, settled_qpos):
        # The button stays where the settle left it (q = 0: it starts at its limit and nothing pushes it).
        target = rand_vec + jnp.array(BUTTON_START) + jnp.array([0.0, BUTTON_TRAVEL, 0.0])
        return settled_qpos, {"coffee_machine": rand_vec}, {"target_pos": target, "obj_init_pos": rand_vec}

    def object_pose(self, data):
        site = self.mj_model.site("buttonStart").id
        return data.site_xpos[site], jnp.array([1.0, 0.0, 0.0, 0.0])  # Meta-World observes a fixed quaternion

    def reward(self, obs, action, live, episode):
        obj, tcp, target = obs[4:7], live["tcp"], episode["target_pos"]
        tcp_to_obj = jnp.linalg.norm(obj - tcp)
        obj_to_target = jnp.abs(target[1] - obj[1])
        near = rewards.tolerance(tcp_to_obj, (0.0, PRESS_RADIUS), jnp.linalg.norm(obj - episode["init_tcp"]))
        pressed = rewards.tolerance(obj_to_target, (0.0, 0.005), BUTTON_TRAVEL)
        reward = 2.0 * rewards.hamacher_product(jnp.maximum(obs[3], 0.0), near)
        reward = jnp.where(tcp_to_obj <= PRESS_RADIUS, reward + 8.0 * pressed, reward)
        return reward, (obj_to_target <= SUCCESS_DEPTH).astype(jnp.float32)
