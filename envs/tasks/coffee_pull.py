"""coffee-pull-v3 (`SawyerCoffeePullEnvV3`, sawyer_coffee.xml; docs/tasks.md): pull the mug out from under the
coffee machine's spout to a goal on the table in front of it.

Scene, observation and reward: envs/objects/coffee.py's `MugEnv` (coffee-push's, word for word in Meta-World);
the machine stands over the mug's start.
"""

from envs.objects.coffee import MugEnv
from envs.registry import register


@register
class CoffeePullV3(MugEnv):
    name = "coffee-pull-v3"
    rand_low = (-0.05, 0.7, -0.001, -0.1, 0.55, -0.001)
    rand_high = (0.05, 0.75, 0.001, 0.1, 0.65, 0.001)
    goal_low = (-0.1, 0.55, -0.001)  # Meta-World's goal_space: the goal range
    goal_high = (0.1, 0.65, 0.001)
    cone, condim = "elliptic", 4  # Meta-World's (docs/tasks.md, coffee-pull-v3)

    def spout_spot(self, obj_init, target):
        return obj_init
