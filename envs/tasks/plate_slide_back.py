"""plate-slide-back-v3 (docs/tasks.md): pull the plate back (-y) out of the cabinet to a goal in front of it."""

from envs.objects.puck import PlateSlideEnv
from envs.registry import register


@register
class PlateSlideBackV3(PlateSlideEnv):
    name = "plate-slide-back-v3"
    rand_low = (0.0, 0.85, 0.0, -0.1, 0.6, 0.015)
    rand_high = (0.0, 0.85, 0.0, 0.1, 0.6, 0.015)
    goal_low = (-0.1, 0.6, 0.015)
    goal_high = (0.1, 0.6, 0.015)
    start_q = (0.0, 0.15)  # the plate starts at (0, 0.75), in the cabinet (obj_init says 0.85)
    cabinet_at = None  # Meta-World writes puck_goal's xpos: no effect
