"""door-unlock-v3 (`SawyerDoorUnlockEnvV3`, sawyer_door_lock.xml; docs/tasks.md): push the safe's lock lever up
from its locked (down) position until its tip is within 2 cm of the goal along x, 10 cm right of its hinge.

Scene: envs/objects/door.py's safe with the lock lever, reset at Meta-World's 1.5708 rad (down). Under the
expert the hand's box pushes the lever (5 of 5 episodes) and brushes the lock's base and the door panel
(1 episode each); a claw and a pad touch the lever on 13 steps of 1 episode (measured): the hand box pairs
with all three, the fingers with the lever.

Reset: the settle deviates from Meta-World's as door-lock's (docs/tasks.md, door-lock-v3 "Reset").
"""

import jax.numpy as jnp

from envs import rewards, scene
from envs.objects.door import LOCK_LENGTH, LOCK_SCALE, LOCK_SUCCESS, DoorLockEnv
from envs.registry import register

SHOULDER_OFFSET = (0.0, 0.055, 0.07)  # Meta-World's offset from the hand (obs[0:3]) to the tracked "shoulder", m


@register
class DoorUnlockV3(DoorLockEnv):
    name = "door-unlock-v3"
    goal_low = (0.0, 0.64, 0.2100)
    goal_high = (0.2, 0.7, 0.2111)
    hand_init_pos = (0.0, 0.6, 0.2)
    lock_q = 1.5708  # Meta-World's `_set_obj_xyz(1.5708)`: locked, the lever pointing down
    observed_site = "lockStartUnlock"
    target_offset = (0.1, -0.04, 0.0)
    pairs = (
        ("hand_box", "lock_lever"),
        ("hand_box", "lock_base"),
        ("hand_box", "lock_door_panel"),
        *scene.finger_pairs("lock_lever"),
    )

    def reward(self, obs, action, live, episode):
        hand, lock = obs[0:3], obs[4:7]
        offset, scale = jnp.array(SHOULDER_OFFSET), jnp.array(LOCK_SCALE)
        shoulder_to_lock = jnp.linalg.norm((hand + offset - lock) * scale)
        shoulder_to_lock_init = jnp.linalg.norm((episode["init_tcp"] + offset - episode["obj_init_pos"]) * scale)
        ready_to_push = rewards.tolerance(shoulder_to_lock, (0.0, 0.02), shoulder_to_lock_init)
        obj_to_target = jnp.abs(episode["target_pos"][0] - lock[0])
        pushed = rewards.tolerance(obj_to_target, (0.0, 0.005), LOCK_LENGTH)
        reward = 2.0 * ready_to_push + 8.0 * pushed
        return reward, (obj_to_target <= LOCK_SUCCESS).astype(jnp.float32)
