"""faucet-open-v3 (`SawyerFaucetOpenEnvV3`, sawyer_faucet.xml; docs/tasks.md): turn the faucet's handle towards +x
until its end is within 7 cm of the goal. Scene, observation and reward: envs/objects/faucet.py's `FaucetEnv`."""

from envs.objects.faucet import FaucetEnv
from envs.registry import register


@register
class FaucetOpenV3(FaucetEnv):
    name = "faucet-open-v3"
    rand_low = (-0.05, 0.8, 0.0)  # the faucet
    rand_high = (0.05, 0.85, 0.0)
    direction = 1.0
    observed_site = "handleStartOpen"
    reach_offset = (-0.04, 0.0, 0.03)  # Meta-World's reward reads obs[4:7] + this
