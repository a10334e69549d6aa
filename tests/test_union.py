"""The union scene (envs/union.py): several families stepped as one physics call, each as in its own scene."""

from __future__ import annotations

import json

import jax
import numpy as np
import pytest
from test_fidelity import DATA

import envs
from envs import experts, scene, union
from envs.task_sets import ML10_TRAIN

# Two elliptic-cone cylinder families and two pyramidal fixture families: two union scenes.
MIXED = ("reach-v3", "handle-pull-v3", "push-v3", "drawer-close-v3")
GROUP = 2  # envs per family


def random_actions(steps: int, batch: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (steps, batch, 4)).astype(np.float32)


def lockstep(ours, theirs, tasks, steps: int):
    """Resets two batch envs on `tasks` (checking their reset observations agree), then steps both with
    the same random actions, yielding (step index, our state, their state) after each step."""
    a, b = jax.jit(ours.reset)(jax.random.PRNGKey(1), tasks), jax.jit(theirs.reset)(jax.random.PRNGKey(1), tasks)
    np.testing.assert_allclose(a.obs, b.obs, atol=1e-6)
    step_a, step_b = jax.jit(ours.step), jax.jit(theirs.step)
    for t, actions in enumerate(random_actions(steps, ours.batch_size)):
        a, b = step_a(a, actions), step_b(b, actions)
        yield t, a, b


def test_scene_groups_split_families_by_cone_and_table():
    names = ("reach-v3", "sweep-into-v3", "door-open-v3", "push-v3", "handle-pull-v3")
    assert union.scene_groups(names) == (("reach-v3", "push-v3"), ("sweep-into-v3",), ("door-open-v3", "handle-pull-v3"))
    assert union.scene_groups(names, cone="elliptic") == (("reach-v3", "door-open-v3", "push-v3", "handle-pull-v3"), ("sweep-into-v3",))


def test_union_spec_refuses_families_with_different_cones_naming_them():
    specs = [envs.make(n).scene_spec() for n in ("reach-v3", "drawer-close-v3")]
    with pytest.raises(ValueError, match=r"share the cone; got reach-v3: elliptic, drawer-close-v3: pyramidal"):
        union.union_spec(specs)
    assert union.union_spec(specs, cone="elliptic").cone == "elliptic"  # mixed_step "union-elliptic"
    with pytest.raises(ValueError, match="cone must be None .* or one of 'pyramidal', 'elliptic'; got 'round'"):
        union.union_spec(specs, cone="round")


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: union.UnionEnv(("reach-v3", "reach-v3")), r"each family once; got \['reach-v3', 'reach-v3'\]"),
        (lambda: union.UnionEnv(("reach-v3", "no-such-v3")), "no-such-v3"),
        (lambda: union.UnionEnv(("reach-v3", "sweep-into-v3")), "share the table"),
        (lambda: union.UnionEnv(("reach-v3",), impl="cuda"), "cuda"),
        (lambda: union.UnionVectorEnv(("reach-v3",), 0), "group_size must be >= 1; got 0"),
        (lambda: union.UnionVectorEnv(("reach-v3", "push-v3", "reach-v3"), 1), "each family once"),
        (lambda: envs.task_sets.get("ML10", mixed_step="joint"), r"mixed_step must be one of 'per-family', 'union', 'union-elliptic', 'auto'; got 'joint'"),
        (lambda: envs.task_sets.batch_env_factory("jax", "auto"), r"needs a resolved mixed_step \(resolve_mixed_step\); got 'auto'"),
    ],
)
def test_bad_union_options_raise_naming_the_value(call, message):
    with pytest.raises(ValueError, match=message):
        call()


@pytest.mark.parametrize(
    ("mixed_step", "impl", "n_families", "resolved"),
    [("auto", "warp", 10, "union"), ("auto", "warp", 1, "per-family"), ("auto", "jax", 10, "per-family"),
     ("union", "jax", 1, "union"), ("union-elliptic", "warp", 10, "union-elliptic"), ("per-family", "warp", 10, "per-family")],
)
def test_auto_mixed_step_is_the_union_for_several_families_under_warp(mixed_step, impl, n_families, resolved):
    assert envs.task_sets.resolve_mixed_step(mixed_step, impl, n_families) == resolved


def test_train_config_validates_mixed_step():
    from mjx_maml.train import TrainConfig

    with pytest.raises(ValueError, match="mixed_step must be one of 'per-family', 'union', 'union-elliptic', 'auto'; got 'joint'"):
        TrainConfig(mixed_step="joint")
    assert TrainConfig().mixed_step == "auto"
    task_set = envs.task_sets.get("ML10", impl="jax", mixed_step="union")
    assert envs.task_sets.mixed_step_of(task_set) == "union"
    assert isinstance(task_set.make_env(("reach-v3", "push-v3"), 1), union.UnionVectorEnv)
    assert envs.task_sets.mixed_step_of(envs.task_sets.get("ML10")) == "per-family"
    assert envs.task_sets.mixed_step_of(envs.task_sets.get("ML10", impl="jax", mixed_step="auto")) == "per-family"
    elliptic = envs.task_sets.get("ML10", impl="jax", mixed_step="union-elliptic")
    assert envs.task_sets.mixed_step_of(elliptic) == "union-elliptic"
    assert len(elliptic.make_env(elliptic.train_families, 1).unions) == 1  # ML10's families share the basic table


def test_union_places_each_family_as_its_scene_and_parks_the_others():
    env = union.UnionEnv(("reach-v3", "push-v3", "pick-place-v3"))
    assert env.mj_model.nv == 9 + 3 * 6  # the robot, three free cylinders
    for i, name in enumerate(env.family_names):
        own = envs.make(name)
        tasks = envs.sample_tasks(jax.random.PRNGKey(i), name, 3, goal_observable=True)
        keys = jax.random.split(jax.random.PRNGKey(0), 3)
        ours, theirs = jax.jit(jax.vmap(env.reset))(keys, tasks), jax.vmap(own.reset)(keys, tasks)
        np.testing.assert_allclose(ours.obs, theirs.obs, atol=1e-6)
        for k, other in enumerate(env.family_names):
            body = env.mj_model.body(f"{scene.family_prefix(k)}{'obj'}").id
            x = np.asarray(ours.data.xpos[:, body, 0])
            if k == i:
                np.testing.assert_allclose(x, np.asarray(theirs.data.xpos[:, own.mj_model.body("obj").id, 0]), atol=1e-6)
            else:  # parked out of the robot's reach (the mocap box ends at |x| = 0.5 m)
                assert (x > union.PARK_SPACING - 0.5).all(), (name, other, x)


def test_every_family_resets_in_its_union_as_in_its_own_scene():
    """Meta-World's 50 families in MT50's unions (one per cone and table: three): each family's reset
    observation equals its own scene's (~1.5 min of reset compiles on the 2-core CPU). (The built-in
    ones: other test modules register families of their own.)"""
    names = envs.TASK_NAMES
    groups = union.scene_groups(names)
    assert sorted(n for g in groups for n in g) == sorted(names)
    keys = jax.random.split(jax.random.PRNGKey(0), 2)
    for group in groups:
        reset = jax.jit(jax.vmap(union.UnionEnv(group).reset))
        for name in group:
            tasks = envs.sample_tasks(jax.random.PRNGKey(1), name, 2, goal_observable=True)
            np.testing.assert_allclose(reset(keys, tasks).obs, jax.vmap(envs.make(name).reset)(keys, tasks).obs,
                                       atol=1e-6, err_msg=name)


def test_a_task_of_a_family_outside_the_union_observes_nan():
    env = union.UnionEnv(("reach-v3", "push-v3"))
    task = jax.tree.map(lambda a: a[0], envs.sample_tasks(jax.random.PRNGKey(0), "drawer-close-v3", 1))
    assert np.isnan(np.asarray(jax.jit(env.reset)(jax.random.PRNGKey(0), task).obs)).all()


def test_union_vector_env_steps_a_mixed_batch_as_vector_env_does():
    """Two union scenes (cones) for four families: the same observations, rewards and successes as one
    scene per family over 40 random steps, up to the solver's rounding."""
    ours, theirs = union.UnionVectorEnv(MIXED, GROUP), envs.VectorEnv(MIXED, GROUP)
    assert [u.family_names for u in ours.unions] == [("reach-v3", "push-v3"), ("handle-pull-v3", "drawer-close-v3")]
    tasks = envs.sample_tasks(jax.random.PRNGKey(0), MIXED, GROUP)
    for t, a, b in lockstep(ours, theirs, tasks, 40):
        np.testing.assert_allclose(a.obs, b.obs, atol=1e-4, err_msg=f"step {t}")
        np.testing.assert_allclose(a.reward, b.reward, atol=1e-3, err_msg=f"step {t}")
        np.testing.assert_array_equal(a.info["success"], b.info["success"])
        np.testing.assert_array_equal(a.info["steps"], t + 1)


def group_of(name: str, cone: str | None) -> tuple[str, ...]:
    return next(g for g in union.scene_groups(ML10_TRAIN, cone) if name in g)


# On the elliptic cone (pairs of condim 3) the peg slips: its expert succeeds on 80 % of the 20 variants
# (its own pyramidal scene: >= 90 %; Meta-World 95 %), so `union-elliptic` moves this family's fidelity.
ELLIPTIC_MISSES = {"peg-insert-side-v3": "the expert reaches 80 % of the variants on the elliptic cone (benchmarks/RESULTS.md §7)"}
EXPERT_CASES = [(name, None) for name in ML10_TRAIN] + [
    pytest.param(name, "elliptic", marks=pytest.mark.xfail(strict=True, reason=ELLIPTIC_MISSES[name])) if name in ELLIPTIC_MISSES
    else (name, "elliptic") for name in ML10_TRAIN]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "cone"), EXPERT_CASES)
def test_scripted_policy_succeeds_on_90_percent_in_ml10s_union_scene(name, cone):
    """Meta-World's expert on 20 variants of each ML10 family, stepped in ML10's union scene of its group
    (`cone` None: the families' own cones, two unions; "elliptic": one union, `--mixed-step union-elliptic`)."""
    succeeded = experts.expert_success(union.UnionEnv(group_of(name, cone), cone=cone), name, 20)
    real = json.loads((DATA / "scripted_success.json").read_text())
    assert succeeded.mean() >= 0.9, f"{name}: {succeeded.mean():.0%} (real Meta-World: {real['tasks'][name]['success_rate']:.0%})"


@pytest.mark.slow
def test_ml10_union_steps_every_family_as_its_own_scene():
    """ML10's ten families, two envs each: the union step against one scene per family over 100 random steps."""
    ours, theirs = union.UnionVectorEnv(ML10_TRAIN, GROUP), envs.VectorEnv(ML10_TRAIN, GROUP)
    tasks = envs.task_sets.get("ML10").sample(jax.random.PRNGKey(0), "train", GROUP)
    for t, a, b in lockstep(ours, theirs, tasks, 100):
        np.testing.assert_allclose(a.obs, b.obs, atol=1e-3, err_msg=f"step {t}")
        np.testing.assert_allclose(a.reward, b.reward, atol=1e-2, err_msg=f"step {t}")


@pytest.mark.skipif(not envs.impls.warp_installed(), reason="warp-lang is not installed (pip install 'mjx_maml[warp]')")
def test_union_under_warp_agrees_with_the_jax_impl():
    """The union scene on MuJoCo Warp (a drawer case parked through the world-static geoms' refresh) against
    the same union on MJX's JAX impl: reset to float32 round-off, 10 random steps within the warp-vs-jax
    bounds of tests/test_warp_impl.py."""
    names, steps = ("door-open-v3", "drawer-close-v3"), 10
    tasks = envs.sample_tasks(jax.random.PRNGKey(0), names, 1)
    runs = {}
    for impl in ("jax", "warp"):
        env = union.UnionVectorEnv(names, 1, impl=impl)
        state = jax.jit(env.reset)(jax.random.PRNGKey(0), tasks)
        step = jax.jit(env.step)
        rewards = []
        for actions in random_actions(steps, env.batch_size):
            state = step(state, actions)
            rewards.append(state.reward)
        runs[impl] = (state.obs, np.stack(rewards))
    np.testing.assert_allclose(runs["warp"][0], runs["jax"][0], atol=5e-3)
    np.testing.assert_allclose(runs["warp"][1], runs["jax"][1], atol=0.05)
