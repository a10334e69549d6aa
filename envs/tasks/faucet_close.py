"""faucet-close-v3 (`SawyerFaucetCloseEnvV3`, sawyer_faucet.xml; docs/tasks.md): turn the faucet's handle towards -x
until its end is within 7 cm of the goal. Scene, observation and reward: envs/objects/faucet.py's `FaucetEnv`."""

from envs.objects.faucet import FaucetEnv
from envs.registry import register


@register
class FaucetCloseV3(FaucetEnv):
    name = "faucet-close-v3"
    rand_low = (-0.1, 0.8, 0.0)  # the faucet
    rand_high = (0.1, 0.85, 0.0)
    direction = -1.0
    observed_site = "handleStartClose"
    reach_offset = (0.0, 0.0, 0.0)  # Meta-World's reward reads obs[4:7] as is
