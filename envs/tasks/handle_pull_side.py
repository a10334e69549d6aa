"""handle-pull-side-v3 (docs/tasks.md): pull up the handle of the sideways housing until its centre is within 8 cm of goalPull."""

import jax.numpy as jnp

from envs import rewards
from envs.objects.handle import HandleEnv
from envs.registry import register

TARGET_RADIUS = 0.05
START_Q = -0.1  # the handle fully down


@register
class HandlePullSideV3(HandleEnv):
    name = "handle-pull-side-v3"
    sideways = True
    cone, condim = "elliptic", 4
    rand_low = (-0.35, 0.65, 0.0)
    rand_high = (-0.25, 0.75, 0.0)
    goal_low = (-0.5, 0.40, 0.05)  # Meta-World's goal_space is the hand box
    goal_high = (0.5, 1.0, 0.5)

    def layout(self, rand_vec, settled_qpos):
        qpos = settled_qpos.at[self.qpos_address("handle_slide")].set(START_Q)
        episode = {
            "target_pos": rand_vec + self.site_offset("goalPull", START_Q),
            "obj_init_pos": rand_vec + self.site_offset("handleCenter", START_Q),  # the observed point at reset
        }
        return qpos, {"box": rand_vec}, episode

    def object_pose(self, data):
        return data.site_xpos[self.mj_model.site("handleCenter").id], jnp.zeros(4)

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        target_to_obj = jnp.linalg.norm(obj - target)  # never below 5.1 cm: handleCenter stops short of goalPull
        in_place = rewards.tolerance(target_to_obj, (0.0, TARGET_RADIUS), jnp.linalg.norm(obj_init - target))
        grasp = rewards.gripper_caging(
            action, obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.032, pad_success_thresh=0.06, object_reach_radius=0.01, xz_thresh=0.01,
        )
        reward = rewards.hamacher_product(grasp, in_place)
        bonus = (jnp.linalg.norm(obj - tcp) < 0.035) & (obs[3] > 0) & (obj[2] - 0.01 > obj_init[2])
        reward = jnp.where(bonus, reward + 1.0 + 5.0 * in_place, reward)
        reward = jnp.where(target_to_obj < TARGET_RADIUS, 10.0, reward)
        return reward, (target_to_obj <= 0.08).astype(jnp.float32)
