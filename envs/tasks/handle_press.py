"""handle-press-v3 (docs/metaworld.md §2.14): press the handle down to within 2 cm of its goal height."""

from envs.objects.handle import HandlePressEnv
from envs.registry import register


@register
class HandlePressV3(HandlePressEnv):
    name = "handle-press-v3"
    rand_low = (-0.1, 0.8, -0.001)
    rand_high = (0.1, 0.9, 0.001)
    goal_low = (-0.1, 0.55, 0.04)
    goal_high = (0.1, 0.70, 0.08)
