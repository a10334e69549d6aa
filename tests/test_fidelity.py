"""Fidelity to the real Meta-World v3 (metaworld 3.1.1), against data recorded from it.

`tests/data/metaworld/` was written by `scripts/record_metaworld_reference.py` in a separate venv with
the real Meta-World (it cannot share this venv's mujoco). The scripted-policy test uses
`metaworld.policies`, the pure-numpy expert policies that import with any mujoco.

The tests run over every registered family; one without recorded data (a task that is not Meta-World's,
such as examples/battery_removal.py, imported here for that reason) is skipped with the reason.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs
from envs import experts, registry, task_sets
from envs.core import sanitize_action
from envs.experts import SCRIPTED_POLICIES as POLICIES
from examples import battery_removal  # noqa: F401  (registers a family without Meta-World data)
from tests.conftest import BATCH, stepping_params

DATA = Path(__file__).parent / "data" / "metaworld"


def reference(name: str) -> dict[str, np.ndarray]:
    """The family's recorded Meta-World data; skips the test for a family that has none."""
    path = DATA / f"{name}.npz"
    if not path.exists():
        pytest.skip(f"{name}: no recorded Meta-World data ({path.relative_to(DATA.parents[2])} does not exist)")
    with np.load(path) as data:
        return dict(data)


def recorded_task_vectors(key: str) -> np.ndarray:
    """Meta-World's task vectors under `key` in tasksets.npz; skips the test where none were recorded."""
    with np.load(DATA / "tasksets.npz") as sets:
        if key not in sets:
            pytest.skip(f"no Meta-World task vectors recorded under {key!r} in tasksets.npz")
        return sets[key]


# Families whose reset settle in Meta-World can touch the task's fixture or object, which our one contact-free
# settle per family (no physics in the reset) cannot follow (docs/tasks.md, door-lock-v3 and disassemble-v3,
# "Reset"): Meta-World's left claw can knock the lock lever (moving the settled hand), and disassemble's peg can
# push the wrench's ring (moving and turning the wrench). On the recorded episodes whose settle touched nothing
# the reset is held to 2 mm like every family's; on the others the observation the touch moves is held to the
# bound measured on the recorded episodes (m).
SETTLE_TOUCH_TOL = 1e-6
# Meta-World's init_tcp (the tcp right after `_reset_hand`) equals that of its contact-free settle to the same
# hand_init_pos (reach-v3's in settle.json) to < 0.1 um on the 30 untouched of door-lock's first 50 MT1 tasks,
# while the slightest touch moves it by 5.6 um.
CONTACT_FREE_SETTLE = "reach-v3"
# Meta-World's wrench orientation after a contact-free settle from its MJCF pose (w, x, y, z), measured with
# the real Meta-World: equal (to 0) on the 29 untouched of disassemble's first 50 MT1 tasks, while the slightest
# touch (the peg grazing the ring, task 26) turns it by 3.4e-6.
CONTACT_FREE_WRENCH_QUAT = (0.70710676269, 1.3643776245e-4, 1.6013821741e-4, 0.70710676839)


def hand_settle_touched(ref: dict[str, np.ndarray]) -> np.ndarray:
    """(E,) bool: whether Meta-World's reset settle of each recorded episode knocked the hand against a fixture.

    Compares the recorded `init_tcp` (E, 3) with Meta-World's contact-free settle (`CONTACT_FREE_SETTLE`'s
    in settle.json), which must have the same `hand_init_pos`.
    """
    free = json.loads((DATA / "settle.json").read_text())["tasks"][CONTACT_FREE_SETTLE]
    if np.abs(ref["hand_init_pos"] - np.asarray(free["hand_init_pos"])).max() > SETTLE_TOUCH_TOL:
        raise ValueError(f"hand_init_pos {ref['hand_init_pos'][0]} differs from {CONTACT_FREE_SETTLE}'s "
                         f"{free['hand_init_pos']}: its settle is no contact-free reference")
    return np.abs(ref["init_tcp"] - np.asarray(free["state_task0"]["init_tcp"])).max(axis=1) > SETTLE_TOUCH_TOL


def wrench_settle_touched(ref: dict[str, np.ndarray]) -> np.ndarray:
    """(E,) bool: whether Meta-World's reset settle of each recorded episode pushed the wrench.

    Compares the recorded reset orientation `reset_obs[:, 7:11]` (E, 4) (kept by `_set_obj_xyz`, which moves
    only the wrench's position) with Meta-World's contact-free settle, `CONTACT_FREE_WRENCH_QUAT`.
    """
    return np.abs(ref["reset_obs"][:, 7:11] - np.asarray(CONTACT_FREE_WRENCH_QUAT)).max(axis=1) > SETTLE_TOUCH_TOL


@dataclasses.dataclass(frozen=True)
class TouchedSettle:
    """What a touched settle moves: `part` of the observation (the hand 0:3 or the object point 4:7), which
    recorded episodes were touched (`touched(ref)` -> (E,) bool), and the bound on those (m)."""

    part: slice
    touched: Callable[[dict[str, np.ndarray]], np.ndarray]
    bound: float


SETTLE_TOUCHED = {
    "door-lock-v3": TouchedSettle(slice(0, 3), hand_settle_touched, 23.0e-3),
    "door-unlock-v3": TouchedSettle(slice(0, 3), hand_settle_touched, 23.8e-3),
    "disassemble-v3": TouchedSettle(slice(4, 7), wrench_settle_touched, 55.6e-3),
}


def _episode_constants(ref: dict[str, np.ndarray], env) -> dict[str, np.ndarray]:
    """The recorded per-episode constants the task's reward reads, under our names."""
    names = ("target_pos", "obj_init_pos", "init_tcp", "hand_init_pos", *env.reference_episode_keys)
    return {k: ref[k] for k in names}


@pytest.mark.parametrize("name", envs.task_names())
def test_reward_and_success_match_recorded_metaworld(name):
    """Same inputs (clipped obs, action, live tcp/pads/qpos, episode constants) -> same reward/success."""
    ref, env = reference(name), envs.make(name)

    def step_reward(obs, action, live, episode):
        return env.reward(obs, sanitize_action(action), live, episode)

    live = {"tcp": ref["tcp"], "left_pad": ref["left_pad"], "right_pad": ref["right_pad"], "qpos": ref["qpos"]}
    live.update(env.reference_live(ref))
    per_episode = jax.vmap(step_reward, in_axes=(0, 0, 0, None))
    reward, success = jax.jit(jax.vmap(per_episode))(ref["obs"], ref["action"], live, _episode_constants(ref, env))
    assert ref["success"].any(), "the reference data must cover successful steps"
    np.testing.assert_allclose(np.asarray(reward), ref["reward"], atol=1e-3, rtol=0)
    np.testing.assert_array_equal(np.asarray(success), ref["success"])


@pytest.mark.parametrize("name", envs.task_names())
def test_reset_places_objects_and_goal_like_metaworld(name):
    ref, env = reference(name), envs.make(name)
    tasks = envs.make_tasks(name, ref["rand_vec"], goal_observable=True)
    n = ref["rand_vec"].shape[0]
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), n), tasks)
    obs = np.asarray(state.obs)
    special = SETTLE_TOUCHED.get(name)
    for part, what in ((slice(0, 3), "settled hand"), (slice(4, 7), "object point")):
        err = np.abs(obs[:, part] - ref["reset_obs"][:, part]).max(axis=1)
        if special is not None and special.part == part:
            touched = special.touched(ref)
            assert touched.any() and not touched.all(), f"{name}: settle touched on episodes {touched.tolist()}"
            assert err[touched].max() <= special.bound, f"{name}: {what} {err[touched] * 1e3} mm off (touched settle)"
            err = err[~touched]
        assert err.max() <= 2e-3, f"{name}: {what} {err * 1e3} mm off (2 mm)"
    np.testing.assert_allclose(obs[:, 11:14], ref["reset_obs"][:, 11:14], atol=2e-3)  # second object (or zeros)
    np.testing.assert_allclose(obs[:, 36:39], ref["reset_obs"][:, 36:39], atol=2e-3)  # goal
    np.testing.assert_allclose(np.asarray(state.info["episode"]["target_pos"]), ref["target_pos"], atol=2e-3)


def test_hand_follows_recorded_metaworld_trajectory():
    """Mocap control without contacts (reach): the hand stays within 2 mm of Meta-World's for 100 steps."""
    ref, env = reference("reach-v3"), envs.make("reach-v3")
    n = ref["rand_vec"].shape[0]
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), n), envs.make_tasks("reach-v3", ref["rand_vec"], True))
    step = jax.jit(jax.vmap(env.step))
    for t in range(100):
        state = step(state, jnp.asarray(ref["action"][:, t], jnp.float32))
        np.testing.assert_allclose(np.asarray(state.obs[:, 0:3]), ref["obs"][:, t, 0:3], atol=2e-3)


@pytest.mark.parametrize("name", stepping_params(envs.task_names()))
def test_scripted_policy_succeeds_on_90_percent_of_20_tasks(get_family_env, name):
    """Meta-World's expert (goal observable) on 20 sampled variants; real Meta-World: see scripted_success.json."""
    if name not in POLICIES:
        pytest.skip(f"{name}: no Meta-World scripted policy")
    fam = get_family_env(name)
    state = fam.reset(jax.random.PRNGKey(1), envs.sample_tasks(jax.random.PRNGKey(0), name, BATCH, goal_observable=True))
    succeeded = experts.run_expert(name, state, fam.step)
    real = json.loads((DATA / "scripted_success.json").read_text())
    assert succeeded.mean() >= 0.9, f"{name}: {succeeded.mean():.0%} (real Meta-World: {real['tasks'][name]['success_rate']:.0%})"


@pytest.mark.parametrize("name", envs.task_names())
@pytest.mark.parametrize("seed", [0, 42])
def test_ml1_task_vectors_equal_metaworld(name, seed):
    train, test = (recorded_task_vectors(f"ML1/{name}/seed{seed}/{split}") for split in ("train", "test"))
    task_set = task_sets.ml1(name, seed)
    k = len(registry.family_class(name).rand_low)
    np.testing.assert_allclose(np.asarray(task_set.train_tasks.rand_vec)[:, :k], train, atol=1e-7)
    np.testing.assert_allclose(np.asarray(task_set.test_tasks.rand_vec)[:, :k], test, atol=1e-7)


def _benchmark_families_or_skip(label: str, recorded: list[str]) -> None:
    """Skips (naming them) while some of a benchmark's families are not implemented: its task vectors
    come from one RNG stream through all of them in order, so none can be checked before all exist."""
    missing = [name for name in recorded if name not in registry.task_names()]
    if missing:
        pytest.skip(f"{label} needs {len(missing)} families not implemented yet: {', '.join(missing)}")


@pytest.mark.parametrize("label", ["ML10", "ML25", "ML45"])
def test_ml_benchmark_task_vectors_equal_metaworld(label):
    """ML10 / ML25 / ML45 (seed=42): train/test families in Meta-World's order and each family's 50 task vectors."""
    seed = 42
    with np.load(DATA / "tasksets.npz") as sets:
        recorded = {split: [str(n) for n in sets[f"{label}/{split}_env_names"]] for split in ("train", "test")}
        vectors = {
            split: {name: sets[f"{label}/seed{seed}/{split}/{name}"] for name in recorded[split]} for split in ("train", "test")
        }
    _benchmark_families_or_skip(label, recorded["train"] + recorded["test"])
    task_set = task_sets.get(label, seed)
    for split in ("train", "test"):
        assert list(task_set.families(split)) == recorded[split]
        tasks = task_set.tasks(split)
        rand_vec = np.asarray(tasks.rand_vec).reshape(len(recorded[split]), task_sets.N_GOALS, -1)
        family = np.asarray(tasks.family).reshape(len(recorded[split]), task_sets.N_GOALS)
        for i, name in enumerate(recorded[split]):
            k = len(registry.family_class(name).rand_low)
            assert (family[i] == registry.family_index(name)).all()
            np.testing.assert_allclose(rand_vec[i, :, :k], vectors[split][name], atol=1e-7, err_msg=f"{split}/{name}")
        assert not np.asarray(tasks.goal_observable).any()


@pytest.mark.parametrize("label", ["MT10", "MT25", "MT50"])
def test_mt_benchmark_task_vectors_equal_metaworld(label):
    """MT10 / MT25 / MT50 (seed=42): the families in Meta-World's order and each family's 50 task vectors, goal observable."""
    seed = 42
    with np.load(DATA / "tasksets.npz") as sets:
        recorded = [str(n) for n in sets[f"{label}/train_env_names"]]
        vectors = {name: sets[f"{label}/seed{seed}/train/{name}"] for name in recorded}
    _benchmark_families_or_skip(label, recorded)
    task_set = task_sets.get(label, seed)
    assert list(task_set.families("train")) == list(task_set.families("test")) == recorded
    tasks = task_set.tasks("train")
    rand_vec = np.asarray(tasks.rand_vec).reshape(len(recorded), task_sets.N_GOALS, -1)
    family = np.asarray(tasks.family).reshape(len(recorded), task_sets.N_GOALS)
    for i, name in enumerate(recorded):
        k = len(registry.family_class(name).rand_low)
        assert (family[i] == registry.family_index(name)).all()
        np.testing.assert_allclose(rand_vec[i, :, :k], vectors[name], atol=1e-7, err_msg=name)
    assert np.asarray(tasks.goal_observable).all()


def test_benchmark_family_lists_equal_metaworld():
    """Our ML25/MT25/ML45/MT50 member lists are Meta-World's, in its order (checked while families are missing too)."""
    with np.load(DATA / "tasksets.npz") as sets:
        def names(key):
            return tuple(str(n) for n in sets[key])

        assert task_sets.ML25_TRAIN == names("ML25/train_env_names") and task_sets.ML25_TEST == names("ML25/test_env_names")
        assert task_sets.ML45_TRAIN == names("ML45/train_env_names") and task_sets.ML45_TEST == names("ML45/test_env_names")
        assert task_sets.MT25 == names("MT25/train_env_names") and task_sets.MT50 == names("MT50/train_env_names")
        assert task_sets.ML10_TRAIN == names("ML10/train_env_names") and task_sets.MT10 == names("MT10/train_env_names")
    assert set(task_sets.MT50) == set(task_sets.ML45_TRAIN + task_sets.ML45_TEST)


def _replay(env, ref: dict, read):
    """Replays a recorded Meta-World episode's actions (`ref["action"]`, from `ref["rand_vec"]`, goal observable)
    in `env` (ours, one env); returns `read(state)` after every step, stacked over steps (NumPy)."""
    task = jax.tree.map(lambda a: a[0], envs.make_tasks(env.name, ref["rand_vec"][None], goal_observable=True))
    state = jax.jit(env.reset)(jax.random.PRNGKey(0), task)

    def body(state, action):
        state = env.step(state, action)
        return state, read(state)

    _, out = jax.jit(lambda s, a: jax.lax.scan(body, s, a))(state, jnp.asarray(ref["action"], jnp.float32))
    return jax.tree.map(np.asarray, out)


def test_drawer_close_push_on_matches_recorded_metaworld():
    """A policy that keeps pushing after closing (benchmarks/RESULTS.md §12): the hand stays at the shut drawer.

    Meta-World's recorded episode (scripts/record_metaworld_reference.py, `record_push_on`: drawer at x 0.098,
    its expert until success, then 420 steps of full +y and half -z) is replayed action by action; the
    mocap follows the same actions in both, so the hand differs only where contacts differ. Meta-World's
    hand stays at y 0.723 (left claw and pad on the handle bar) with the drawer shut (q +0.004, on the back
    wall). Ours: the one finger box per finger (claw and pad joined, no 1 mm margin) sinks through the bar
    under the accumulated mocap pull and stops 4 cm further on, at the drawer front (y 0.762); the drawer
    stays shut. Tolerances: reward 1e-5 from step 150 (both 10: shut), return 1 %, hand 5 cm, drawer q
    1 cm. Before the case collided (commit history), the hand went into the case (y 0.90) and the drawer
    reopened to q -0.027 (3.2 cm off).
    """
    with np.load(DATA / "drawer-close-v3_push_on.npz") as data:
        ref = dict(data)
    env = envs.make("drawer-close-v3")
    qadr = env.qpos_address("goal_slidey")
    hand, q, reward = _replay(env, ref, lambda state: (state.obs[0:3], state.data.qpos[qadr], state.reward))
    np.testing.assert_allclose(reward[150:], ref["reward"][150:], atol=1e-5, rtol=0)
    np.testing.assert_allclose(reward.sum(), ref["reward"].sum(), rtol=0.01)
    np.testing.assert_allclose(hand, ref["hand"], atol=0.05, rtol=0)
    np.testing.assert_allclose(q, ref["drawer_q"], atol=0.01, rtol=0)


NOISY_TOLERANCE = 0.1  # success-rate margin below Meta-World's (2 of 20 episodes)
NOISY_STEPS = 3  # a first success "at Meta-World's step": within this many steps of it
# Per set: (success-rate margin below Meta-World's, episodes that must succeed at Meta-World's step or None).
# shelf-place is strict (benchmarks/RESULTS.md §13): 20/20 as in Meta-World, 18 at its step (tasks 5 and 14
# take another path: 104 vs 145 and 113 vs 98).
NOISY_CHECKS = {
    "push-v3/issue19": (NOISY_TOLERANCE, None),
    "push-v3/mt1": (NOISY_TOLERANCE, None),
    "shelf-place-v3/mt1": (0.0, 18),
    # handle-pull under noise of std 1 (the action's whole range), whose fingers meet the housing and the
    # grip as an exploring policy's do: Meta-World 19 of 20 (benchmarks/RESULTS.md §15).
    "handle-pull-v3/mt1-sigma1": (NOISY_TOLERANCE, None),
}


def _noisy_expert_set(key: str) -> dict:
    sets = json.loads((DATA / "noisy_expert.json").read_text())
    return sets["meta"], sets["sets"][key]


@pytest.mark.parametrize(
    "key",
    [
        "push-v3/issue19",
        "shelf-place-v3/mt1",
        "handle-pull-v3/mt1-sigma1",
        pytest.param("push-v3/mt1", marks=pytest.mark.slow),
    ],
)
def test_noisy_expert_success_matches_recorded_metaworld(get_family_env, key):
    """Meta-World's expert with the same pre-drawn N(0, sigma) action noise as recorded in Meta-World.

    `noisy_expert.json` (scripts/record_metaworld_reference.py --only noisy_expert; issue 19 item 5): per
    set, 20 episodes, episode e on task vector rand_vec[e] with noise `default_rng([0, crc32(task), e])
    .normal(0, sigma, (500, 4))` added to the expert's action (sigma 0.1, the handle-pull set's 1); success
    at any step of 500. Ours must reach Meta-World's success rate within the set's margin in NOISY_CHECKS
    (shelf-place: equal) and, where it names a count, that many episodes must succeed within NOISY_STEPS
    of Meta-World's step.
    "push-v3/issue19" is the issue's push task under 20 noise draws (before the fix, benchmarks/RESULTS.md
    §13: 16/20 here against Meta-World's 20/20); shelf-place was 19/20 before its fix (task 14 failed).
    """
    import zlib

    import metaworld.policies

    meta, ref = _noisy_expert_set(key)
    name = ref["task"]
    fam = get_family_env(name)
    n = len(ref["rand_vec"])
    assert n == BATCH, f"{key}: {n} episodes recorded, the family env has {BATCH}"
    noise = np.stack([
        np.random.default_rng([meta["noise_seed"], zlib.crc32(name.encode()), e]).normal(0.0, ref.get("sigma", meta["sigma"]), (envs.EPISODE_LENGTH, 4))
        for e in range(n)
    ])
    np.testing.assert_allclose(np.abs(noise).sum(axis=(1, 2)), ref["noise_abs_sum"], rtol=1e-9)  # same draws
    policy = getattr(metaworld.policies, POLICIES[name])()
    k = len(registry.family_class(name).rand_low)
    state = fam.reset(jax.random.PRNGKey(0), envs.make_tasks(name, np.asarray(ref["rand_vec"])[:, :k], goal_observable=True))
    first = np.full(n, -1)
    for t in range(envs.EPISODE_LENGTH):
        obs = np.asarray(state.obs, np.float64)
        actions = np.stack([np.asarray(policy.get_action(o), np.float64) + noise[i, t] for i, o in enumerate(obs)]).astype(np.float32)
        state = fam.step(state, jnp.asarray(actions))
        first[(first < 0) & (np.asarray(state.info["success"]) > 0)] = t + 1
        if (first > 0).all():
            break
    rate = (first > 0).mean()
    tolerance, at_step = NOISY_CHECKS[key]
    steps = f"first-success steps {first.tolist()}, Meta-World's {ref['first_success_steps']}"
    assert rate >= ref["success_rate"] - tolerance, f"{key}: ours {rate:.0%}, Meta-World {ref['success_rate']:.0%} ({steps})"
    if at_step is not None:
        mw = np.asarray(ref["first_success_steps"])
        near = ((first > 0) & (mw > 0) & (np.abs(first - mw) <= NOISY_STEPS)).sum()
        assert near >= at_step, f"{key}: {near} episodes within {NOISY_STEPS} steps of Meta-World's, need {at_step} ({steps})"


def test_stick_push_touching_matches_recorded_metaworld():
    """stick-push's success needs both pads touching the stick (Meta-World's `touching_main_object`); ours is a
    box-overlap test (envs/tasks/stick_push.py). Our model's kinematics at each recorded Meta-World qpos must
    give Meta-World's contact state on every recorded step where success reads it: there (gripper open, stick
    lifted) the recorded grasp_success is exactly the touching."""
    import mujoco

    from envs import sawyer, scene
    from envs.objects.stick import boxes_overlap
    from envs.tasks.stick_push import PAD_MARGIN

    name = "stick-push-v3"
    ref, env = reference(name), envs.make(name)
    model, data = env.mj_model, mujoco.MjData(env.mj_model)
    recorded = {j["name"]: j["qposadr"] for j in json.loads(str(ref["meta"]))["joints"] if j["name"]}
    hinges = [*sawyer.ARM_JOINTS, *sawyer.FINGER_JOINTS, "obj_slidex", "obj_slidey"]
    stick, recorded_stick = env.qpos_address("stickjoint"), sawyer.recorded_qpos_address(ref, "stick")
    geoms = [model.geom(g).id for g in (*scene.FINGER_GEOMS, "objGeom")]
    poses = []
    for qpos in ref["qpos"].reshape(-1, ref["qpos"].shape[-1]):
        for joint in hinges:
            data.qpos[env.qpos_address(joint)] = qpos[recorded[joint]]
        data.qpos[stick : stick + 7] = qpos[recorded_stick : recorded_stick + 7]
        mujoco.mj_kinematics(model, data)
        poses.append((data.geom_xpos[geoms].copy(), data.geom_xmat[geoms].reshape(-1, 3, 3).copy()))
    pos, mat = (jnp.asarray(np.stack(p), jnp.float32) for p in zip(*poses))
    size = jnp.asarray(model.geom_size[geoms], jnp.float32)

    def touching(pos, mat):
        return boxes_overlap(pos[0], mat[0], size[0], pos[2], mat[2], size[2] + PAD_MARGIN) & boxes_overlap(
            pos[1], mat[1], size[1], pos[2], mat[2], size[2] + PAD_MARGIN
        )

    ours = np.asarray(jax.jit(jax.vmap(touching))(pos, mat)).reshape(ref["qpos"].shape[:2])
    read = (ref["obs"][..., 3] > 0) & (ref["obs"][..., 6] - 0.01 > ref["stick_init_pos"][:, None, 2])
    assert read.sum() >= 100, f"only {read.sum()} recorded steps where success reads touching"
    np.testing.assert_array_equal(ours[read], ref["info_grasp_success"][read] > 0)


def test_handle_housing_stops_the_hand_as_in_recorded_metaworld():
    """The hand pushed into the side of handle-pull's housing stops at its wall, as in Meta-World.

    Meta-World's recorded episode (scripts/record_metaworld_reference.py, `record_housing_push`): the hand goes
    to 16 cm beside the housing's +x wall (fingers closed), then pushes at full speed in -x for 60 steps and
    stops at x 0.1125 against Meta-World's hull `handle_press_col1` (its hand mesh first, then the fingers).
    Replayed action by action: ours must stay within 3 cm of Meta-World's hand at every step (ours is at
    x 0.095 after the 60 steps: only the fingers meet the hull's box here, on the pyramidal cone, and the
    hand's mesh is not a collider). Before the housing collided (benchmarks/RESULTS.md §15) the hand passed
    through it, 49 cm off by the last step.
    """
    with np.load(DATA / "handle-pull-v3_housing_push.npz") as data:
        ref = dict(data)
    hand = _replay(envs.make("handle-pull-v3"), ref, lambda state: state.obs[0:3])
    np.testing.assert_allclose(hand, ref["hand"], atol=0.03, rtol=0)
