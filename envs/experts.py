"""Meta-World's scripted experts for our families, and the success rate of one in a scene of ours.

`SCRIPTED_POLICIES` names the class in `metaworld.policies` (Meta-World's hand-written expert, which
reads the goal-observable observation) of each family that has one. `expert_success` runs it on a
batch of variants, as Meta-World's own scripted-policy check does (tests/test_fidelity.py; its
recorded rates in tests/data/metaworld/scripted_success.json): an env succeeds if its success flag is
set at any step of the episode. Needs the `metaworld` package (the test extra).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from envs.core import EPISODE_LENGTH

SCRIPTED_POLICIES = {
    "reach-v3": "SawyerReachV3Policy",
    "push-v3": "SawyerPushV3Policy",
    "sweep-into-v3": "SawyerSweepIntoV3Policy",
    "handle-pull-v3": "SawyerHandlePullV3Policy",
    "drawer-close-v3": "SawyerDrawerCloseV3Policy",
    "pick-place-v3": "SawyerPickPlaceV3Policy",
    "door-open-v3": "SawyerDoorOpenV3Policy",
    "drawer-open-v3": "SawyerDrawerOpenV3Policy",
    "button-press-v3": "SawyerButtonPressV3Policy",
    "window-open-v3": "SawyerWindowOpenV3Policy",
    "sweep-v3": "SawyerSweepV3Policy",
    "coffee-push-v3": "SawyerCoffeePushV3Policy",
    "button-press-topdown-v3": "SawyerButtonPressTopdownV3Policy",
    "lever-pull-v3": "SawyerLeverPullV3Policy",
    "peg-insert-side-v3": "SawyerPegInsertionSideV3Policy",
    "basketball-v3": "SawyerBasketballV3Policy",
    "door-close-v3": "SawyerDoorCloseV3Policy",
    "shelf-place-v3": "SawyerShelfPlaceV3Policy",
    "window-close-v3": "SawyerWindowCloseV3Policy",
    "button-press-wall-v3": "SawyerButtonPressWallV3Policy",
    "button-press-topdown-wall-v3": "SawyerButtonPressTopdownWallV3Policy",
    "reach-wall-v3": "SawyerReachWallV3Policy",
    "push-wall-v3": "SawyerPushWallV3Policy",
    "handle-press-v3": "SawyerHandlePressV3Policy",
    "handle-press-side-v3": "SawyerHandlePressSideV3Policy",
    "handle-pull-side-v3": "SawyerHandlePullSideV3Policy",
    "push-back-v3": "SawyerPushBackV3Policy",
    "plate-slide-v3": "SawyerPlateSlideV3Policy",
    "plate-slide-side-v3": "SawyerPlateSlideSideV3Policy",
    "plate-slide-back-v3": "SawyerPlateSlideBackV3Policy",
    "plate-slide-back-side-v3": "SawyerPlateSlideBackSideV3Policy",
    "coffee-button-v3": "SawyerCoffeeButtonV3Policy",
    "coffee-pull-v3": "SawyerCoffeePullV3Policy",
    "dial-turn-v3": "SawyerDialTurnV3Policy",
    "faucet-open-v3": "SawyerFaucetOpenV3Policy",
    "faucet-close-v3": "SawyerFaucetCloseV3Policy",
    "hand-insert-v3": "SawyerHandInsertV3Policy",
    "pick-out-of-hole-v3": "SawyerPickOutOfHoleV3Policy",
    "pick-place-wall-v3": "SawyerPickPlaceWallV3Policy",
    "stick-push-v3": "SawyerStickPushV3Policy",
    "stick-pull-v3": "SawyerStickPullV3Policy",
    "hammer-v3": "SawyerHammerV3Policy",
    "box-close-v3": "SawyerBoxCloseV3Policy",
    "bin-picking-v3": "SawyerBinPickingV3Policy",
    "peg-unplug-side-v3": "SawyerPegUnplugSideV3Policy",
    "assembly-v3": "SawyerAssemblyV3Policy",
    "soccer-v3": "SawyerSoccerV3Policy",
    "door-lock-v3": "SawyerDoorLockV3Policy",
    "door-unlock-v3": "SawyerDoorUnlockV3Policy",
    "disassemble-v3": "SawyerDisassembleV3Policy",
}


def expert_success(env, name: str, variants: int, seed: int = 0) -> np.ndarray:
    """(variants,) bool: whether Meta-World's expert for `name` succeeded in each of `variants` sampled
    variants (goal observable, sampled with PRNGKey(seed), reset with PRNGKey(seed + 1)) of `env`, any
    env with `reset(key, task)` and `step(state, action)` for the family (its own `SawyerEnv`, a
    `union.UnionEnv` holding it), within one episode of `EPISODE_LENGTH` steps (`run_expert`)."""
    import envs

    policy_class(name)  # an unknown family fails before anything compiles
    tasks = envs.sample_tasks(jax.random.PRNGKey(seed), name, variants, goal_observable=True)
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(seed + 1), variants), tasks)
    return run_expert(name, state, jax.jit(jax.vmap(env.step)))


def run_expert(name: str, state, step) -> np.ndarray:
    """(B,) bool: whether Meta-World's expert for `name`, acting from B reset envs' `state` through the
    batched `step(state, actions (B, 4)) -> state`, set each env's success flag within `EPISODE_LENGTH`
    steps (stops early once every env has)."""
    policy = policy_class(name)()
    succeeded = np.zeros(np.shape(state.reward), bool)
    for _ in range(EPISODE_LENGTH):
        actions = np.stack([policy.get_action(o) for o in np.asarray(state.obs, np.float64)])
        state = step(state, jnp.asarray(actions, jnp.float32))
        succeeded |= np.asarray(state.info["success"]) > 0
        if succeeded.all():
            break
    return succeeded


def policy_class(name: str) -> type:
    """Meta-World's scripted-policy class for family `name` (`SCRIPTED_POLICIES`)."""
    if name not in SCRIPTED_POLICIES:
        raise ValueError(f"{name!r} has no Meta-World scripted policy; families with one: {', '.join(SCRIPTED_POLICIES)}")
    import metaworld.policies

    return getattr(metaworld.policies, SCRIPTED_POLICIES[name])
