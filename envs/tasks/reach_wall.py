"""reach-wall-v3 (docs/tasks.md): bring the tool-centre point within 5 cm of a goal in the air behind a wall."""

from envs import rewards
from envs.objects.cylinder import FLAT_CYLINDER_BODY, FLAT_CYLINDER_PAIRS, CylinderEnv
from envs.objects.wall import BLOCK_WALL, WALL_PAIRS
from envs.registry import register


@register
class ReachWallV3(CylinderEnv):
    name = "reach-wall-v3"
    rand_low = (-0.05, 0.6, 0.015, -0.05, 0.85, 0.05)
    rand_high = (0.05, 0.65, 0.015, 0.05, 0.9, 0.3)
    goal_low = (-0.05, 0.85, 0.05)
    goal_high = (0.05, 0.9, 0.3)
    cylinder_body = FLAT_CYLINDER_BODY
    cylinder_pairs = FLAT_CYLINDER_PAIRS
    extra_bodies = BLOCK_WALL
    extra_pairs = WALL_PAIRS

    def layout(self, rand_vec, settled_qpos):
        return self.object_and_goal_layout("objjoint", rand_vec, settled_qpos)  # the distractor cylinder

    def reward(self, obs, action, live, episode):
        return rewards.reach(live["tcp"], episode["target_pos"], episode["hand_init_pos"])
