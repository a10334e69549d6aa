"""coffee-push-v3 (docs/metaworld.md §2.18): push the mug across the table to the spot under the coffee machine's spout.

Scene, observation and reward: envs/objects/coffee.py's `MugEnv`; the machine stands over the goal.
"""

from envs.objects.coffee import MugEnv
from envs.registry import register


@register
class CoffeePushV3(MugEnv):
    name = "coffee-push-v3"
    rand_low = (-0.1, 0.55, -0.001, -0.05, 0.7, -0.001)
    rand_high = (0.1, 0.65, 0.001, 0.05, 0.75, 0.001)
    goal_low = (-0.05, 0.7, -0.001)
    goal_high = (0.05, 0.75, 0.001)

    def spout_spot(self, obj_init, target):
        return target
