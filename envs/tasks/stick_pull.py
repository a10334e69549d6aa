"""stick-pull-v3 (docs/tasks.md): hook the stick into the thermos handle and pull the thermos to the goal.

Measured in Meta-World under the scripted policy (5 episodes): the fingers and the table touch the
stick; the stick touches the handle's bar and its bottom arm (10-60 steps per episode); the fingers
touch the bar and the top arm (up to ~35 steps), the hand the bar, the top arm and the thermos body
(<= 14 steps). The pairs: the stick against the bar and both arms, the fingers against the bar and the
top arm (each pair is evaluated every substep: the hand's few steps are left out).
"""

import jax.numpy as jnp

from envs import rewards, scene
from envs.objects.stick import STICK_END, STICK_Z, StickEnv, stick_held
from envs.registry import register
from envs.sawyer import recorded_body_point

TARGET_RADIUS = 0.05  # compute_reward's _TARGET_RADIUS
SUCCESS_RADIUS = 0.12  # the handle's distance to the target for success (and the reward's 10)
CONTAINER_OFFSET = (0.05, 0.0, 0.0)  # the reward's container point: the handle (obs[11:14]) + this
YZ_SCALING = (1.0, 1.0, 2.0)  # the stick-to-container distance weighs z twice
# `_stick_is_inserted`: the stick's end at or beyond the handle in x, within these of it in y and z.
INSERTED_Y, INSERTED_Z = 0.04, 0.06


def stick_is_inserted(handle, stick_end):
    """Meta-World's `_stick_is_inserted` for the handle (3,) and the stick's end (3,), m. Returns () bool."""
    return (stick_end[0] >= handle[0]) & (jnp.abs(stick_end[1] - handle[1]) <= INSERTED_Y) & (jnp.abs(stick_end[2] - handle[2]) <= INSERTED_Z)


@register
class StickPullV3(StickEnv):
    name = "stick-pull-v3"
    rand_low = (-0.1, 0.55, 0.0, 0.35, 0.45, 0.0199)
    rand_high = (0.0, 0.65, 0.001, 0.45, 0.55, 0.0201)
    goal_low = (0.35, 0.45, 0.0199)
    goal_high = (0.45, 0.55, 0.0201)
    mocap_low = (-0.5, 0.35, 0.05)  # Meta-World's hand_low for this task (y 0.35, not 0.40)
    thermos_slides = (0.0, 0.09)  # obj_init_qpos: the handle's loop (insertion) at y 0.6
    second_offset = (0.0, 0.0, 0.0)  # obs[11:14] = the insertion site
    extra_pairs = (
        tuple(("objGeom", g) for g in ("handle_bar", "handle_top", "handle_bottom"))
        + scene.finger_pairs("handle_bar", "handle_top")
        + tuple(("hand_box", g) for g in ("handle_bar", "handle_top", "thermos_body"))
    )

    def layout(self, rand_vec, settled_qpos):
        return self.stick_layout(rand_vec, settled_qpos, STICK_Z)

    def live_extra(self, data):
        return {"stick_end": data.site_xpos[self.mj_model.site("stick_end").id]}

    def reference_live(self, ref):
        return {"stick_end": recorded_body_point(ref, "stick", STICK_END)}

    def reward(self, obs, action, live, episode):
        tcp, target, stick_init, obj_init = live["tcp"], episode["target_pos"], episode["stick_init_pos"], episode["obj_init_pos"]
        stick, handle = obs[4:7], obs[11:14]
        offset, scale = jnp.array(CONTAINER_OFFSET), jnp.array(YZ_SCALING)
        container, container_init = handle + offset, obj_init + offset
        stick_in_place = rewards.tolerance(
            jnp.linalg.norm((stick - container) * scale), (0.0, TARGET_RADIUS), jnp.linalg.norm((stick_init - container_init) * scale)
        )
        stick_in_place_2 = rewards.tolerance(jnp.linalg.norm(stick - target), (0.0, TARGET_RADIUS), jnp.linalg.norm(stick_init - target))
        container_in_place = rewards.tolerance(
            jnp.linalg.norm(container - target), (0.0, TARGET_RADIUS), jnp.linalg.norm(obj_init - target)
        )
        # The base caging, whose margins read obj_init_pos: the thermos base here, not the stick.
        grasp = rewards.gripper_caging(
            action, stick, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.014, pad_success_thresh=0.05, object_reach_radius=0.01, xz_thresh=0.01,
        )
        held = stick_held(stick, tcp, obs[3], stick_init)
        grasp = jnp.where(held, 1.0, grasp)
        grasped_in_place = rewards.hamacher_product(grasp, stick_in_place)
        inserted = stick_is_inserted(handle, live["stick_end"])
        near = jnp.linalg.norm(handle - target) <= SUCCESS_RADIUS
        reward = jnp.where(held, 1.0 + grasped_in_place + 5.0 * stick_in_place, grasped_in_place)
        reward = jnp.where(held & inserted, 6.0 + grasped_in_place + 2.0 * stick_in_place_2 + container_in_place, reward)
        reward = jnp.where(held & inserted & near, 10.0, reward)
        return reward, (near & inserted).astype(jnp.float32)
