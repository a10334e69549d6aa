"""reach-v3 (docs/metaworld.md §2.1): bring the gripper's tool-centre point within 5 cm of a goal in the air."""

from envs import rewards
from envs.objects.cylinder import CylinderEnv
from envs.registry import register


@register
class ReachV3(CylinderEnv):
    name = "reach-v3"
    rand_low = (-0.1, 0.6, 0.02, -0.1, 0.8, 0.05)
    rand_high = (0.1, 0.7, 0.02, 0.1, 0.9, 0.3)
    goal_low = (-0.1, 0.8, 0.05)
    goal_high = (0.1, 0.9, 0.3)

    def layout(self, rand_vec, settled_qpos):
        return self.object_and_goal_layout("objjoint", rand_vec, settled_qpos)  # the distractor cylinder

    def reward(self, obs, action, live, episode):
        return rewards.reach(live["tcp"], episode["target_pos"], episode["hand_init_pos"])
