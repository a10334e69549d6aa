"""handle-press-side-v3 (docs/tasks.md): press down the handle of the sideways housing (the handle points +x)."""

from envs.objects.handle import HandlePressEnv
from envs.registry import register


@register
class HandlePressSideV3(HandlePressEnv):
    name = "handle-press-side-v3"
    sideways = True
    rand_low = (-0.35, 0.65, -0.001)
    rand_high = (-0.25, 0.75, 0.001)
    goal_low = (-0.5, 0.40, 0.05)  # Meta-World's goal_space is the hand box
    goal_high = (0.5, 1.0, 0.5)
