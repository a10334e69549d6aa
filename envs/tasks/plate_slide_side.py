"""plate-slide-side-v3 (docs/tasks.md): slide the plate sideways (-x) into the turned cabinet."""

from envs import scene
from envs.objects.puck import PlateSlideEnv
from envs.registry import register


@register
class PlateSlideSideV3(PlateSlideEnv):
    name = "plate-slide-side-v3"
    rand_low = (0.0, 0.6, 0.0, -0.3, 0.54, 0.0)
    rand_high = (0.0, 0.6, 0.0, -0.25, 0.66, 0.0)
    goal_low = (-0.3, 0.54, 0.0)
    goal_high = (-0.25, 0.66, 0.0)
    sideway = True
    cabinet_at = None  # Meta-World writes puck_goal's xpos: no effect
    extra_pairs = scene.finger_pairs("table_top")  # the expert pushes with the fingers on the table (measured)
