"""handle-pull-v3 (docs/metaworld.md §2.13): pull the handle up from its lowest position to within 5 cm of the top."""

import jax.numpy as jnp

from envs import rewards
from envs.objects.handle import HandleEnv
from envs.registry import register


@register
class HandlePullV3(HandleEnv):
    name = "handle-pull-v3"
    rand_low = (-0.1, 0.8, -0.001)
    rand_high = (0.1, 0.9, 0.001)
    goal_low = (-0.1, 0.55, 0.04)
    goal_high = (0.1, 0.70, 0.18)

    def layout(self, rand_vec, settled_qpos):
        qpos = settled_qpos.at[self.qpos_address("handle_slide")].set(-0.1)  # handle fully down
        goal_pull = jnp.asarray(self.mj_model.site("goalPull").pos)
        episode = {"target_pos": rand_vec + goal_pull, "obj_init_pos": rand_vec}  # obj_init is the box
        return qpos, {"box": rand_vec}, episode

    def object_pose(self, data):
        return data.site_xpos[self.mj_model.site("handleRight").id], jnp.zeros(4)

    def reward(self, obs, action, live, episode):
        obj, tcp, target, obj_init = obs[4:7], live["tcp"], episode["target_pos"], episode["obj_init_pos"]
        target_to_obj = jnp.abs(target[2] - obj[2])
        in_place = rewards.tolerance(target_to_obj, (0.0, 0.05), jnp.abs(target[2] - obj_init[2]))
        grasp = rewards.gripper_caging(
            action, obj, obj_init, tcp, episode["init_tcp"], live["left_pad"], live["right_pad"],
            obj_radius=0.022, pad_success_thresh=0.05, object_reach_radius=0.01, xz_thresh=0.01,
        )
        reward = rewards.hamacher_product(grasp, in_place)
        # Meta-World compares obj.y with obj_init.z here (always true); kept as is.
        bonus = (jnp.linalg.norm(obj - tcp) < 0.035) & (obs[3] > 0) & (obj[1] - 0.01 > obj_init[2])
        reward = jnp.where(bonus, reward + 1.0 + 5.0 * in_place, reward)
        reward = jnp.where(target_to_obj < 0.05, 10.0, reward)
        return reward, (target_to_obj <= 0.05).astype(jnp.float32)
