"""door-lock-v3 (`SawyerDoorLockEnvV3`, sawyer_door_lock.xml; docs/tasks.md): turn the safe's lock lever down
(about its hinge along y) until its tip is within 2 cm of the goal height, 10 cm below its start.

Scene: envs/objects/door.py's safe with the lock lever. Under the expert the left claw and pad push the lever
down, and the left claw touches the lock's base (9 steps of 1 of 5 episodes, measured): the fingers pair with both.

Reset: as every family, one contact-free settle (docs/tasks.md, door-lock-v3 "Reset"); Meta-World's left claw
knocks the lever during its settle on 20 of its first 50 MT1 tasks: its settled hand is then up to 27 mm from ours.
"""

import jax.numpy as jnp

from envs import rewards, scene
from envs.objects.door import LOCK_LENGTH, LOCK_SCALE, LOCK_SUCCESS, DoorLockEnv
from envs.registry import register


@register
class DoorLockV3(DoorLockEnv):
    name = "door-lock-v3"
    goal_low = (-0.5, 0.40, -0.15)  # Meta-World's goal_space is the hand box
    goal_high = (0.5, 1.0, 0.5)
    hand_init_pos = (0.0, 0.6, 0.2)
    lock_q = None  # Meta-World does not reset the lever: the settle leaves it 1.3e-4 rad below horizontal (sagged)
    observed_site = "lockStartLock"
    target_offset = (0.0, -0.04, -0.1)
    pairs = scene.finger_pairs("lock_lever", "lock_base")

    def reward(self, obs, action, live, episode):
        obj, pad, target = obs[4:7], live["left_pad"], episode["target_pos"]
        scale = jnp.array(LOCK_SCALE)
        pad_to_obj = jnp.linalg.norm((obj - pad) * scale)
        # Meta-World's margin reads `init_left_pad`, a live view of the left pad's position: the current pad.
        near_lock = rewards.tolerance(pad_to_obj, (0.0, 0.01), pad_to_obj)
        obj_to_target = jnp.abs(target[2] - obj[2])
        pressed = rewards.tolerance(obj_to_target, (0.0, 0.005), LOCK_LENGTH)
        reward = 2.0 * rewards.hamacher_product(jnp.maximum(obs[3], 0.0), near_lock) + 8.0 * pressed
        return reward, (obj_to_target <= LOCK_SUCCESS).astype(jnp.float32)
