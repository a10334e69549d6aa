"""impl="warp" (MuJoCo Warp through mujoco-mjx's FFI) against impl="jax" (envs/impls.py, envs/warp_physics.py).

Runs on the CPU, where Warp's kernels run slowly (~80 ms per step of 3 envs on the 2-core VM) and
compile once (~2 min, cached in ~/.cache/warp; the JAX side in the persistent compilation cache).
Each family's two rollouts (3 envs, fixed per-env placements, fixed open-loop actions that bring the
gripper into contact) are computed once per module and shared by its tests.

Tolerances (measured on this CPU, benchmarks/RESULTS.md §4): before any contact the two
implementations agree to float32 round-off (hand 6e-6 m after one step; reset observations to 2e-7).
Contacts make rollouts chaotic: in the jax impl alone, changing every action by 1e-4 (1 um of mocap
motion per step) moves push-v3's puck by 7e-4 m and its reward by 1e-2 within 40 steps, about what
warp changes (1.6e-3 m, 2.2e-2 within 30 steps). Largest warp-vs-jax differences over these rollouts
(hand, object, reward): push-v3 3.3e-3 m, 1.6e-3 m, 2.2e-2; drawer-close-v3 1.8e-3 m, 0 (the drawer
stays), 7.5e-3; button-press-v3 5.4e-4 m, 5.8e-4 m, 4.3e-3. The bounds (`ROLLOUTS`) are 2.5-4x those.
Success flags must be equal (no plan reaches success: all 0 in both).
"""

from __future__ import annotations

import functools
import importlib.util

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mujoco import mjx

import envs
from envs import impls, registry, task_sets

WARP = impls.warp_installed()
needs_warp = pytest.mark.skipif(not WARP, reason="warp-lang is not installed (pip install 'mjx_maml[warp]')")

# Per family: (rand vectors of its 3 envs, the plan of `open_loop_actions`, steps, tolerances:
# reward, object/hand position (m)).
ROLLOUTS = {
    # The puck: approach behind it at table height, then push it forward (+y).
    "push-v3": dict(rand=[[-0.08, 0.62, 0.02, 0.05, 0.85, 0.01], [0.0, 0.65, 0.02, -0.05, 0.8, 0.02],
                          [0.08, 0.68, 0.02, 0.0, 0.9, 0.015]],
                    steps=30, reward_tol=0.05, pos_tol=8e-3),
    # The case, moved per env to x = +-0.09 (its make_data pose is at x = 0): land the fingers on its
    # top where the make_data case does not reach (the world-static geoms' refresh decides this).
    "drawer-close-v3": dict(rand=[[-0.09, 0.9, 0.0], [0.09, 0.9, 0.0], [-0.06, 0.9, 0.0]],
                            steps=48, move_steps=30, reward_tol=0.02, pos_tol=5e-3),
    # The button (its box moved per env): approach in front of it, then press it (+y).
    "button-press-v3": dict(rand=[[-0.08, 0.85, 0.115], [0.0, 0.88, 0.115], [0.08, 0.9, 0.115]],
                            steps=30, reward_tol=0.015, pos_tol=2e-3),
}


def open_loop_actions(name: str, reset_obs: np.ndarray, rand: np.ndarray, steps: int, move_steps: int) -> np.ndarray:
    """(steps, B, 4) fixed actions: a straight move of the mocap to an approach point, then a push.

    The same arrays drive both impls (computed from the jax impl's reset observation, which the warp
    impl's equals to 2e-7), with fixed random noise on top; the gripper effort is random.
    """
    hand, obj = reset_obs[:, 0:3], reset_obs[:, 4:7]
    if name == "drawer-close-v3":
        x = rand[:, 0] + np.sign(rand[:, 0]) * 0.06
        approach, push = np.stack([x, np.full_like(x, 0.92), np.full_like(x, 0.26)], 1), np.array([0.0, 0.0, -1.0])
    elif name == "push-v3":
        approach, push = obj + np.array([0.0, -0.06, 0.03]), np.array([0.0, 1.0, 0.0])
    else:
        approach, push = obj + np.array([0.0, -0.05, 0.0]), np.array([0.0, 1.0, 0.0])
    move = np.clip((approach - hand) / (0.01 * move_steps), -1, 1)  # mocap: 1 cm per unit action and step
    xyz = np.concatenate([np.repeat(move[None], move_steps, 0), np.broadcast_to(push, (steps - move_steps,) + move.shape)])
    noise = np.asarray(jax.random.uniform(jax.random.PRNGKey(3), (steps, len(rand), 4), minval=-1, maxval=1))
    return np.concatenate([np.clip(xyz + 0.1 * noise[..., :3], -1, 1), noise[..., 3:]], -1).astype(np.float32)


def rollout(env, tasks, actions):
    """(reset State, per step: reward (T, B), success (T, B), obs (T, B, 39)) of a jitted vmapped scan."""
    reset = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), tasks.rand_vec.shape[0]), tasks)

    def body(state, action):
        state = jax.vmap(env.step)(state, action)
        return state, (state.reward, state.info["success"], state.obs)

    _, out = jax.jit(lambda s, a: jax.lax.scan(body, s, a))(reset, jnp.asarray(actions))
    return reset, tuple(np.asarray(x) for x in out)


@functools.lru_cache(maxsize=None)
def rollout_inputs(name: str):
    """(tasks, actions) of `name`'s plan: its 3 envs' tasks and the open-loop actions both impls step."""
    plan = ROLLOUTS[name]
    rand = np.asarray(plan["rand"], np.float32)
    tasks = envs.make_tasks(name, rand, goal_observable=True)
    jax_env = envs.make(name, "jax")
    reset_obs = np.asarray(jax.jit(jax.vmap(jax_env.reset))(jax.random.split(jax.random.PRNGKey(0), len(rand)), tasks).obs)
    return tasks, open_loop_actions(name, reset_obs, rand, plan["steps"], plan.get("move_steps", plan["steps"] * 2 // 3))


@functools.lru_cache(maxsize=None)
def rollouts(name: str):
    """{impl: (reset State, outputs)} of `name`'s plan under both impls, with the same tasks and actions."""
    return {impl: rollout(envs.make(name, impl), *rollout_inputs(name)) for impl in impls.IMPLS}


# ----------------------------------------------------------------------------- errors (no warp needed)
@pytest.mark.parametrize("call", [
    lambda: envs.make("push-v3", impl="wrap"),
    lambda: envs.VectorEnv(("push-v3",), 2, impl="wrap"),
    lambda: task_sets.get("ML1:push-v3", impl="wrap"),
    lambda: registry.family_class("push-v3")(impl="auto"),  # an env is built for a resolved impl only
])
def test_bad_impl_values_raise_before_anything_is_built(call):
    with pytest.raises(ValueError, match=r"impl must be one of 'jax', 'warp'.*; got '(wrap|auto)'"):
        call()


def test_warp_without_warp_lang_names_the_install_command(monkeypatch):
    monkeypatch.setattr(impls, "warp_installed", lambda: False)
    for call in (lambda: envs.make("reach-v3", "warp"), lambda: envs.VectorEnv(("reach-v3",), 2, impl="warp")):
        with pytest.raises(ImportError, match=r"pip install 'mjx_maml\[warp\]'"):
            call()
    assert impls.resolve("auto") == "jax"


def test_warp_installed_matches_mjx():
    assert WARP == (importlib.util.find_spec("warp") is not None)


# ----------------------------------------------------------------------------- warp
@needs_warp
def test_buffers_are_sized_per_scene_from_upper_bounds():
    for name in ("push-v3", "drawer-close-v3"):
        jax_env, warp_env = envs.make(name), envs.make(name, "warp")
        physics = warp_env._warp
        # At least MJX's own per-env slots (it gives every pair a fixed number of contacts and rows).
        assert physics.contacts_per_world >= jax_env._data0._impl.contact.dist.shape[0]
        assert physics.njmax >= jax_env._data0._impl.efc_J.shape[0]
        assert warp_env._data0._impl.naconmax == physics.contacts_per_world and warp_env._data0._impl.njmax == physics.njmax
    assert envs.make("push-v3", "warp")._warp.contacts_per_world == 4 + 2 * 2  # cylinder-plane 4, 2 capsule-box 2


@needs_warp
@pytest.mark.parametrize("name", ["drawer-close-v3", "button-press-v3"])
def test_reset_places_world_static_geoms_per_env(name):
    """Warp never updates the poses of geoms welded to the world after make_data; the envs move such
    fixtures per env (body_pos), and the reset must recompute them (without it: >= 6 cm off)."""
    warp_env = envs.make(name, "warp")
    plan = ROLLOUTS[name]
    tasks = envs.make_tasks(name, np.asarray(plan["rand"], np.float32), goal_observable=True)
    keys = jax.random.split(jax.random.PRNGKey(0), len(plan["rand"]))
    reset = {impl: jax.jit(jax.vmap(envs.make(name, impl).reset))(keys, tasks) for impl in impls.IMPLS}
    for field in ("geom_xpos", "geom_xmat", "xpos", "site_xpos"):
        np.testing.assert_allclose(getattr(reset["warp"].data, field), getattr(reset["jax"].data, field), atol=1e-5,
                                   err_msg=field)
    np.testing.assert_allclose(reset["warp"].obs, reset["jax"].obs, atol=1e-5)
    # What Warp's kinematics alone leaves there: the make_data poses of the fixture's static geoms.
    unrefreshed = jax.jit(jax.vmap(lambda bp, q: mjx.kinematics(warp_env._model(bp), warp_env._data0.replace(qpos=q))))(
        reset["warp"].info["body_pos"], reset["warp"].data.qpos)
    moved = np.abs(np.asarray(unrefreshed.geom_xpos - reset["jax"].data.geom_xpos)).max(axis=(0, 2))
    assert moved[warp_env._warp.static_geom_ids].max() > 0.06


@needs_warp
@pytest.mark.parametrize("name", list(ROLLOUTS))
def test_rollout_agrees_with_the_jax_impl(name):
    plan = ROLLOUTS[name]
    (reset_j, (reward_j, success_j, obs_j)), (reset_w, (reward_w, success_w, obs_w)) = (
        rollouts(name)["jax"], rollouts(name)["warp"])
    np.testing.assert_allclose(reset_w.obs, reset_j.obs, atol=1e-5)
    np.testing.assert_allclose(reward_w, reward_j, atol=plan["reward_tol"], rtol=0)
    np.testing.assert_array_equal(success_w, success_j)
    np.testing.assert_allclose(obs_w[..., 0:3], obs_j[..., 0:3], atol=plan["pos_tol"], err_msg="hand")
    np.testing.assert_allclose(obs_w[..., 4:7], obs_j[..., 4:7], atol=plan["pos_tol"], err_msg="object")
    # The plan touches the object (else the comparison says little): it moved, or the hand was stopped.
    if name != "drawer-close-v3":
        assert np.abs(obs_j[-1, :, 4:7] - np.asarray(reset_j.obs)[:, 4:7]).max() > 5e-3


@needs_warp
def test_drawer_fingers_land_on_the_case_top_moved_per_env():
    """The drawer-close plan lowers the fingers onto the (per-env) case top, beside where make_data
    placed it: the hand stops on it (z > 0.19 m) in both impls; without the refresh of the world-static
    geoms Warp's fingers sink through it (to z 0.15 m within 48 steps, 7.7 cm below the jax impl's)."""
    for impl in impls.IMPLS:
        obs = rollouts("drawer-close-v3")[impl][1][2]
        assert obs[-1, :, 2].min() > 0.19, (impl, obs[-1, :, 2])


@needs_warp
def test_contact_buffer_overflow_raises_a_clear_error(monkeypatch):
    """Buffers too small for the scene (here: 1 contact per world; push's puck alone has 4 on the
    table) stop the step with an error naming the scene and the sizes, never dropping contacts."""
    from envs import warp_physics

    monkeypatch.setattr(warp_physics, "contact_capacity", lambda mjm: 1)
    env = registry.family_class("push-v3")("warp")  # not envs.make's cached env
    tasks = envs.make_tasks("push-v3", np.asarray(ROLLOUTS["push-v3"]["rand"][:2], np.float32), True)
    state = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(0), 2), tasks)
    with pytest.raises(Exception, match=r"push-v3 \(impl='warp'\): MuJoCo Warp's buffers overflowed \(narrowphase"
                                        r"\).*naconmax 2 \(1 per world x 2 worlds"):
        jax.block_until_ready(jax.jit(jax.vmap(env.step))(state, jnp.zeros((2, 4))))


@needs_warp
def test_overflow_check_switch_is_validated_and_off_skips_the_check(monkeypatch):
    """$MJX_MAML_WARP_OVERFLOW_CHECK (benchmarks only): a bad value is refused naming it; "off" steps
    the same too-small buffers without the check (what the check costs is measured that way)."""
    from envs import warp_physics

    monkeypatch.setenv(warp_physics.OVERFLOW_CHECK_VAR, "sometimes")
    with pytest.raises(ValueError, match=r"MJX_MAML_WARP_OVERFLOW_CHECK must be one of 'step', 'every-step', "
                                         r"'off'; got 'sometimes'"):
        registry.family_class("push-v3")("warp")
    monkeypatch.setenv(warp_physics.OVERFLOW_CHECK_VAR, "off")
    monkeypatch.setattr(warp_physics, "contact_capacity", lambda mjm: 1)
    env = registry.family_class("push-v3")("warp")
    tasks = envs.make_tasks("push-v3", np.asarray(ROLLOUTS["push-v3"]["rand"][:2], np.float32), True)
    state = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(0), 2), tasks)
    jax.block_until_ready(jax.jit(jax.vmap(env.step))(state, jnp.zeros((2, 4))))


@needs_warp
@pytest.mark.parametrize("name", ["push-v3", "drawer-close-v3"])
def test_the_fused_step_equals_the_substeps_bit_for_bit(name, monkeypatch):
    """$MJX_MAML_WARP_STEP_CALLS=fused (one Warp call per env step: FRAME_SKIP steps and the kinematics
    pass) runs the kernels of the default's six calls in the same order: every reward, success flag
    and observation of the contact-making rollout is equal (drawer-close-v3: fixtures moved per env)."""
    from envs import warp_physics

    monkeypatch.setenv(warp_physics.STEP_CALLS_VAR, "fused")
    env = registry.family_class(name)("warp")  # envs.make's cached env was built with the default
    assert env._warp.step_calls == "fused"
    for substeps, one_call in zip(rollouts(name)["warp"][1], rollout(env, *rollout_inputs(name))[1]):
        np.testing.assert_array_equal(substeps, one_call)


@needs_warp
@pytest.mark.parametrize("var", ["STEP_CALLS_VAR", "GRAPH_MODE_VAR"])
def test_step_switches_are_validated_naming_the_value(var, monkeypatch):
    from envs import warp_physics

    monkeypatch.setenv(getattr(warp_physics, var), "fast")
    with pytest.raises(ValueError, match=rf"\${getattr(warp_physics, var)} must be one of '.*'; got 'fast'"):
        registry.family_class("push-v3")("warp")


@needs_warp
def test_the_host_callback_runs_only_in_a_step_that_overflowed(monkeypatch):
    """The default check tests Warp's buffer bits on the device and calls back to the host only where
    one is set: two steps within push's buffers make no callback, where "every-step" (what each step
    did before; benchmarks) makes one per step (a step that overflows still raises:
    test_contact_buffer_overflow_raises_a_clear_error)."""
    from envs import warp_physics

    calls = []
    monkeypatch.setattr(warp_physics.WarpPhysics, "check_overflow", lambda self, overflow, *a, **k: calls.append(
        int(np.bitwise_or.reduce(np.asarray(overflow).reshape(-1)) & self._overflow_bits)))
    tasks = envs.make_tasks("push-v3", np.asarray(ROLLOUTS["push-v3"]["rand"][:2], np.float32), True)
    for check, expected in (("step", []), ("every-step", [0, 0])):
        monkeypatch.setenv(warp_physics.OVERFLOW_CHECK_VAR, check)
        env = registry.family_class("push-v3")("warp")
        state = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(0), 2), tasks)
        step = jax.jit(jax.vmap(env.step))
        calls.clear()
        for _ in range(2):
            state = step(state, jnp.zeros((2, 4)))
        jax.block_until_ready(state)
        jax.effects_barrier()
        assert calls == expected, check


@needs_warp
def test_autoreset_select_keeps_the_shared_contact_buffer():
    from envs.autoreset import _where

    env = envs.make("push-v3", "warp")
    tasks = envs.make_tasks("push-v3", np.asarray(ROLLOUTS["push-v3"]["rand"], np.float32), True)
    a, b = (jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(0), 3), t)
            for t in (tasks, envs.make_tasks("push-v3", np.asarray(ROLLOUTS["push-v3"]["rand"][::-1], np.float32), True)))
    mask = np.array([True, False, True])
    mixed = _where(jnp.asarray(mask), a, b)
    np.testing.assert_array_equal(mixed.data.qpos, np.where(mask[:, None], a.data.qpos, b.data.qpos))
    assert mixed.data._impl.contact__dist.shape == b.data._impl.contact__dist.shape


def test_external_stream_wrappers_are_kept_so_a_late_delete_cannot_unregister_the_stream():
    """Warp's registry of streams has one entry per CUDA stream; each wrapper of an external stream
    registers it and its `__del__` erases it. A stand-in with that registry: without
    `keep_external_streams` an old wrapper deleted after a newer one registered leaves the stream
    unknown (what failed the mixed ML10 program on the GPU); with it there is one wrapper per stream,
    registered once, and Warp's own streams are created as before."""
    import gc

    from envs import warp_physics

    def stand_in():
        registry = {}

        class Stream:
            def __init__(self, device=None, priority=0, **kwargs):
                self.cuda_stream = kwargs.get("cuda_stream", object())
                self.external = "cuda_stream" in kwargs
                registry[self.cuda_stream] = registry.get(self.cuda_stream, 0) + 1

            def __del__(self):
                registry.pop(self.cuda_stream, None)  # Warp erases the entry whatever registered it

        return Stream, registry

    xla_stream = 0x7F00
    Stream, registry = stand_in()
    old = Stream("cuda:0", cuda_stream=xla_stream)
    new = Stream("cuda:0", cuda_stream=xla_stream)
    del old
    gc.collect()
    assert xla_stream not in registry and new.cuda_stream == xla_stream  # the failure, reproduced

    Stream, registry = stand_in()
    warp_physics.keep_external_streams(Stream, device_name=str)
    warp_physics.keep_external_streams(Stream, device_name=str)  # idempotent
    first = Stream("cuda:0", cuda_stream=xla_stream)
    again = Stream("cuda:0", cuda_stream=xla_stream)
    other_device = Stream("cuda:1", cuda_stream=xla_stream)
    assert again is first and other_device is not first
    del first, again
    gc.collect()
    assert registry[xla_stream] == 2  # once per device, never erased
    own_a, own_b = Stream("cuda:0"), Stream("cuda:0")
    assert own_a is not own_b and not own_a.external and len(registry) == 3  # the external one and Warp's two
