"""plate-slide-v3 (docs/metaworld.md §2.19): slide the plate forward (+y) into the cabinet, within 7 cm of the goal."""

from envs.objects.puck import PlateSlideEnv
from envs.registry import register


@register
class PlateSlideV3(PlateSlideEnv):
    name = "plate-slide-v3"
    rand_low = (0.0, 0.6, 0.0, -0.1, 0.85, 0.0)
    rand_high = (0.0, 0.6, 0.0, 0.1, 0.9, 0.0)
    goal_low = (-0.1, 0.85, 0.0)
    goal_high = (0.1, 0.9, 0.0)
    shaped = True
