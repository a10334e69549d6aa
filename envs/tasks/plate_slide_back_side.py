"""plate-slide-back-side-v3 (docs/tasks.md): pull the plate out of the turned cabinet (+x) to a goal beside it."""

from envs.objects.puck import PlateSlideEnv
from envs.registry import register


@register
class PlateSlideBackSideV3(PlateSlideEnv):
    name = "plate-slide-back-side-v3"
    rand_low = (-0.25, 0.6, 0.0, -0.05, 0.6, 0.015)
    rand_high = (-0.25, 0.6, 0.0, 0.15, 0.6, 0.015)
    goal_low = (-0.05, 0.6, 0.015)
    goal_high = (0.15, 0.6, 0.015)
    sideway = True
    start_q = (-0.15, 0.0)  # the plate starts at (-0.15, 0.6)
    cabinet_at = "object"  # puck_goal <- (-0.25, 0.6, 0)
