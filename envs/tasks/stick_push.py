"""stick-push-v3 (docs/tasks.md): pick the stick up and push the thermos with it to the goal (within 12 cm).

Measured in Meta-World under the scripted policy (3 episodes): the fingers and the table touch the stick,
the stick touches the thermos body (about 6 steps per episode) and the hand touches it too (3-4 steps,
while pushing): those are the pairs. Success also needs both pads touching the stick
(`touching_main_object`); here: both finger boxes overlap the stick's box grown by the pads' 1 mm margin
(`live_extra`; tests/test_fidelity.py checks it on the recorded states).
"""

import jax.numpy as jnp
import numpy as np

from envs import rewards, scene
from envs.objects.stick import INSERTION, LIFT, StickEnv, boxes_overlap, stick_held
from envs.registry import register

TARGET_RADIUS = 0.12  # compute_reward's _TARGET_RADIUS; also the success radius of the thermos
STICK_GRASP_OFFSET = (0.015, 0.0, 0.0)  # the reward's stick point: obs[4:7] + this
PAD_MARGIN = 0.001  # Meta-World's pads touch (with force) from 1 mm away: their geom margin


@register
class StickPushV3(StickEnv):
    name = "stick-push-v3"
    rand_low = (-0.08, 0.58, 0.0, 0.399, 0.55, 0.1319)
    rand_high = (-0.03, 0.62, 0.001, 0.401, 0.6, 0.1321)
    goal_low = (0.399, 0.55, 0.1319)
    goal_high = (0.401, 0.6, 0.1321)
    thermos_slides = (0.0, 0.0)
    second_offset = (0.0, 0.09, 0.0)  # obs[11:14] = insertion + (0, 0.09, 0): the thermos axis at z 0.132
    extra_pairs = (("objGeom", "thermos_body"), ("hand_box", "thermos_body"))

    def layout(self, rand_vec, settled_qpos):
        # The target's z is the insertion site's height, read before the thermos is placed (it only slides).
        return self.stick_layout(rand_vec, settled_qpos, INSERTION[2])

    def live_extra(self, data):
        """`touching`: both fingers' boxes overlap the stick's grown by PAD_MARGIN (Meta-World: both pads push
        on objGeom). On Meta-World's 200 recorded steps where success reads it, this equals Meta-World's
        contact state on all 200 (199 without the margin; docs/tasks.md)."""
        stick = self.mj_model.geom("objGeom").id
        size = jnp.asarray(self.mj_model.geom_size, jnp.float32)
        mats = data.geom_xmat.reshape(-1, 3, 3)

        def overlaps(finger):
            g = self.mj_model.geom(finger).id
            return boxes_overlap(data.geom_xpos[g], mats[g], size[g], data.geom_xpos[stick], mats[stick], size[stick] + PAD_MARGIN)

        return {"touching": jnp.all(jnp.array([overlaps(f) for f in scene.FINGER_GEOMS]))}

    def reference_live(self, ref):
        # Meta-World's grasp_success = touching ∧ obs[3] > 0 ∧ stick lifted; success reads touching only in
        # that conjunction, so the recorded grasp_success stands in for the recorded contact state.
        return {"touching": np.asarray(ref["info_grasp_success"]) > 0}

    def reward(self, obs, action, live, episode):
        tcp, target, stick_init = live["tcp"], episode["target_pos"], episode["stick_init_pos"]
        stick = obs[4:7] + jnp.array(STICK_GRASP_OFFSET)
        container = obs[11:14]
        stick_in_place = rewards.tolerance(
            jnp.linalg.norm(stick - target), (0.0, TARGET_RADIUS), jnp.linalg.norm(stick_init - target) - TARGET_RADIUS
        )
        container_to_target = jnp.linalg.norm(container - target)
        container_in_place = rewards.tolerance(
            container_to_target, (0.0, TARGET_RADIUS), jnp.linalg.norm(episode["obj_init_pos"] - target) - TARGET_RADIUS
        )
        # Meta-World's own caging: the stick's initial position for both margins.
        grasp = rewards.gripper_caging(
            action, stick, stick_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.04, pad_success_thresh=0.05, object_reach_radius=0.01, xz_thresh=0.01,
        )
        held = stick_held(stick, tcp, obs[3], stick_init)
        reward = jnp.where(held, 2.0 + 5.0 * stick_in_place + 3.0 * container_in_place, grasp)
        reward = jnp.where(held & (container_to_target <= TARGET_RADIUS), 10.0, reward)
        # evaluate_state: grasp_success (touching, gripper not shut, stick lifted) and the thermos in place.
        lifted = (obs[3] > 0) & (obs[6] - LIFT > stick_init[2])
        success = live["touching"] & lifted & (container_to_target <= TARGET_RADIUS)
        return reward, success.astype(jnp.float32)
