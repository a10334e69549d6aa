"""`mjx_maml.export` (a run's policy as NumPy arrays with its MJX score) and the NumPy forward pass of
scripts/score_in_metaworld.py, on a tiny point-mass run with observation standardisation."""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_maml import export, runs, train
from mjx_maml.policy import GaussianMLP, Policy
from tests import pointmass  # noqa: F401  (registers test:pointmass2)
from tests.scripts import load_script
from tests.test_evaluate import RUN_ARGS

GOALS, HORIZON, ADAPT_STEPS, EPISODES = 3, 12, 2, 2


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "run"
    train.main([*RUN_ARGS, "--normalize-obs", "--success-bonus", "5", "--out-dir", str(out)])
    return out


@pytest.fixture(scope="module")
def exported(run_dir):
    export.main(["--run-dir", str(run_dir), "--goals", str(GOALS), "--horizon", str(HORIZON), "--adapt-steps",
                 str(ADAPT_STEPS), "--episodes", str(EPISODES), "--adapt-horizon", str(HORIZON), "--seed", "3"])
    return dict(np.load(run_dir / "policy.npz"))


def scorer():
    return load_script("scripts/score_in_metaworld.py")


def test_export_holds_the_network_statistics_goals_and_meta(run_dir, exported):
    meta = json.loads(str(exported["meta"]))
    assert meta["format"] == export.FORMAT and meta["task_set"] == "test:pointmass2" and meta["split"] == "test"
    assert meta["hidden_sizes"] == [8] and meta["horizon"] == HORIZON and meta["iteration"] == 2
    assert (meta["adapt_steps"], meta["adapt_episodes"], meta["adapt_horizon"], meta["adapt_seed"]) == (ADAPT_STEPS, EPISODES, HORIZON, 3)
    assert exported["kernel_0"].shape == (39, 8) and exported["kernel_1"].shape == (8, 4)
    assert float(exported["obs_count"]) > 0  # --normalize-obs: the checkpoint's statistics travel along
    run = runs.load_run(run_dir)
    families = run.task_set.test_families
    assert exported["goal_family"].tolist() == [f for f in families for _ in range(GOALS)]
    np.testing.assert_array_equal(exported["goal_rand_vec"][:GOALS], np.asarray(run.task_set.test_tasks.rand_vec)[:GOALS])
    assert exported["mjx_success"].shape == exported["mjx_return"].shape == (len(families) * GOALS,)
    first = exported["mjx_first_success"]
    assert ((first > 0) == (exported["mjx_success"] > 0)).all() and (first <= HORIZON).all()


def test_numpy_forward_passes_match_the_policy(run_dir, exported):
    """The export's and the scorer's NumPy policies both give the JAX policy's mean action."""
    run = runs.load_run(run_dir)
    adapter = run.learner.adapter(run.state)
    obs = np.random.default_rng(0).normal(0, 0.5, (16, 39)).astype(np.float32)
    mean, _ = adapter.policy.apply(adapter.params, jnp.asarray(obs))
    np.testing.assert_allclose(export.numpy_policy(exported)(obs), np.asarray(mean), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(scorer().numpy_policy(exported)(obs[0]), np.asarray(mean[0]), rtol=1e-4, atol=1e-5)


def test_mjx_score_is_the_numpy_policys_closed_loop(run_dir, exported):
    """Stepping the env with the exported NumPy policy reproduces the stored MJX score: the export is
    the policy that was scored."""
    run = runs.load_run(run_dir)
    families = run.task_set.test_families
    env = run.task_set.make_env(families, GOALS)
    from envs import layout

    tasks = layout.pick_variants(run.task_set.test_tasks, len(families), np.tile(np.arange(GOALS), (len(families), 1)))
    act = export.numpy_policy(exported)
    state = env.reset(jax.random.PRNGKey(0), tasks)
    ret, success = np.zeros(env.batch_size), np.zeros(env.batch_size)
    for _ in range(HORIZON):
        state = env.step(state, jnp.asarray(np.clip(act(np.asarray(state.obs)), -1, 1), jnp.float32))
        ret += np.asarray(state.reward)
        success = np.maximum(success, np.asarray(state.info["success"]))
    np.testing.assert_allclose(ret, exported["mjx_return"], rtol=1e-3, atol=1e-3)
    np.testing.assert_array_equal(success, exported["mjx_success"])


def goal_tasks(run):
    from envs import layout

    families = run.task_set.test_families
    return layout.pick_variants(run.task_set.test_tasks, len(families), np.tile(np.arange(GOALS), (len(families), 1)))


def test_adapted_mjx_score_is_the_evaluations(run_dir, exported):
    """The export's score after K updates is what `python -m mjx_maml.evaluate`'s curve measures at k = K
    for the same seed, episodes and horizon."""
    from mjx_maml.adaptation import update_curve
    from mjx_maml.evaluate import per_task

    run = runs.load_run(run_dir)
    adapter, families, tasks = run.learner.adapter(run.state), run.task_set.test_families, goal_tasks(run)
    n = len(families) * GOALS
    theta = per_task(adapter.params, n)
    curve = jax.jit(lambda theta, tasks: update_curve(
        run.task_set.make_env(families, GOALS * EPISODES), run.task_set.make_env(families, GOALS), adapter.policy.apply,
        adapter.update, adapter.advantage_fn, theta, jax.vmap(adapter.init_opt_state)(theta), tasks,
        jax.random.PRNGKey(3), ADAPT_STEPS, HORIZON, (0, ADAPT_STEPS)))(theta, tasks)
    np.testing.assert_array_equal(exported["mjx_success"], np.asarray(curve.eval_success[0]))
    np.testing.assert_array_equal(exported["mjx_adapted_success"], np.asarray(curve.eval_success[1]))
    np.testing.assert_allclose(exported["mjx_adapted_return"], np.asarray(curve.eval_return[1]), rtol=1e-4, atol=1e-4)
    assert not np.allclose(exported["mjx_adapted_return"], exported["mjx_return"])  # the updates moved the policy


class OneEnv:
    """One env of a batch env behind the Gymnasium-style `reset()` / `step(action)` the scorer plays
    Meta-World's envs with, recording the actions it is given."""

    def __init__(self, env, task):
        self.env, self.task, self.actions = env, task, []

    def reset(self):
        self.state = self.env.reset(jax.random.PRNGKey(0), self.task)
        return np.asarray(self.state.obs[0]), {}

    def step(self, action):
        self.actions.append(np.asarray(action))
        self.state = self.env.step(self.state, jnp.asarray(action, jnp.float32)[None])
        info = {"success": float(self.state.info["success"][0])}
        return np.asarray(self.state.obs[0]), float(self.state.reward[0]), False, False, info


def test_the_scorer_adapts_with_the_learners_own_update(run_dir, exported):
    """The scorer's adaptation in another simulator (here the MJX env stepped from NumPy, one episode at
    a time): episodes sampled with the export's network and std, then the exported `adapt_fn`, equal the
    learner's update (advantages and inner step) on the same episodes, computed in JAX."""
    from mjx_maml.rollout import Trajectory

    module, run = scorer(), runs.load_run(run_dir)
    adapter, tasks = run.learner.adapter(run.state), goal_tasks(run)
    env = OneEnv(run.task_set.make_env(run.task_set.test_families[:1], 1), jax.tree.map(lambda x: x[:1], tasks))
    update = module.load_adaptation(exported)
    adapted = module.adapt_in_env(env, lambda: env.reset()[0], exported, update, 1, EPISODES, HORIZON, np.random.default_rng(0))

    # Replay: the same episodes (the env is deterministic given the actions; the scorer's noise is NumPy's).
    rng, played = np.random.default_rng(0), []
    for _ in range(EPISODES):
        played.append(module.play(env, lambda: env.reset()[0], module.sampling_policy(exported, rng), HORIZON)[:4])
    obs, action, reward, success = (jnp.asarray(np.stack(x)) for x in zip(*played))
    traj = Trajectory(obs, action, adapter.policy.log_prob(adapter.params, obs, action), reward, success)
    expected, _ = adapter.update(adapter.params, adapter.init_opt_state(adapter.params), traj,
                                 adapter.advantage_fn(obs, reward, success))
    for name, value in export.network_arrays(expected).items():
        np.testing.assert_allclose(adapted[name], value, rtol=1e-4, atol=1e-6, err_msg=name)
    assert not np.allclose(adapted["kernel_0"], exported["kernel_0"])
    assert np.abs(np.stack(env.actions)).max() <= 1.0  # the env got clipped actions


def test_the_exported_update_reads_success(run_dir, exported):
    """`adapt_fn` takes each step's success, which the run's success bonus adds to the reward its
    advantages see: on the same episodes, other success flags give another update, the learner's own."""
    from mjx_maml.rollout import Trajectory

    module, run = scorer(), runs.load_run(run_dir)
    adapter = run.learner.adapter(run.state)
    assert run.config.success_bonus == 5.0
    rng = np.random.default_rng(1)
    obs = rng.normal(0, 0.5, (EPISODES, HORIZON, 39)).astype(np.float32)
    action = rng.normal(0, 1, (EPISODES, HORIZON, 4)).astype(np.float32)
    reward = rng.uniform(0, 1, (EPISODES, HORIZON)).astype(np.float32)
    success = np.zeros((EPISODES, HORIZON), np.float32)
    success[0, HORIZON // 2:] = 1.0
    update = module.load_adaptation(exported)
    with_success = update(module.network_of(exported), obs, action, reward, success)
    without = update(module.network_of(exported), obs, action, reward, np.zeros_like(success))
    assert not np.allclose(with_success["kernel_0"], without["kernel_0"])
    traj = Trajectory(*map(jnp.asarray, (obs, action)), adapter.policy.log_prob(adapter.params, obs, action), *map(jnp.asarray, (reward, success)))
    expected, _ = adapter.update(adapter.params, adapter.init_opt_state(adapter.params), traj,
                                 adapter.advantage_fn(obs, reward, success))
    for name, value in export.network_arrays(expected).items():
        np.testing.assert_allclose(with_success[name], value, rtol=1e-4, atol=1e-6, err_msg=name)


@pytest.mark.parametrize(("args", "message"), [
    (["--goals", "0"], "goals must be in [1, 50]"),
    (["--horizon", "501"], "horizon must be in [1, 500]"),
    (["--out", "policy.json"], "out must name a .npz file"),
    (["--adapt-steps", "-1"], "adapt_steps must be >= 0"),
    (["--adapt-horizon", "501"], "adapt_horizon must be at most 500"),
])
def test_bad_arguments_exit_2_naming_the_value(args, message, run_dir, capsys):
    with pytest.raises(SystemExit) as exit_info:
        export.main(["--run-dir", str(run_dir), *args])
    assert exit_info.value.code == 2 and message in capsys.readouterr().err


def test_a_file_in_the_way_of_the_output_is_refused_before_loading(run_dir, tmp_path, capsys):
    (tmp_path / "file").write_text("")
    with pytest.raises(SystemExit) as exit_info:
        export.main(["--run-dir", str(run_dir), "--out", str(tmp_path / "file" / "policy.npz")])
    assert exit_info.value.code == 2 and "is a file, not a directory" in capsys.readouterr().err


def test_a_missing_run_dir_is_refused_and_not_created(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        export.main(["--run-dir", str(tmp_path / "typo")])
    assert exit_info.value.code == 2 and "typo" in capsys.readouterr().err
    assert not (tmp_path / "typo").exists()


def test_the_scorer_refuses_bad_input_before_meta_world_starts(exported, tmp_path, capsys):
    module = scorer()
    assert module.main([str(tmp_path / "missing.npz")]) == 2
    assert "cannot read" in capsys.readouterr().err
    old = tmp_path / "old.npz"
    np.savez(old, **{k: v for k, v in exported.items() if k != "adapt_fn"})
    assert module.main([str(old), "--adapt-steps", "1"]) == 2
    assert "holds no adapt_fn" in capsys.readouterr().err
    assert module.main([str(old), "--adapt-steps", "-1"]) == 2
    assert "--adapt-steps must be >= 0" in capsys.readouterr().err


def test_a_cavia_policys_context_is_exported_and_used_by_both_forward_passes():
    """`--context-size` runs: the `context` parameter travels in the export, and the export's and the
    scorer's NumPy policies append it to the observation as the network does."""
    policy = Policy(GaussianMLP(4, (8,), context_size=3), 39)
    params = policy.init(jax.random.PRNGKey(0))
    params = jax.tree_util.tree_map_with_path(
        lambda path, x: jnp.array([0.5, -1.0, 2.0]) if str(getattr(path[-1], "key", "")) == "context" else x, params)
    arrays = {**export.network_arrays(params), "obs_mean": np.zeros(39, np.float32), "obs_var": np.ones(39, np.float32),
              "obs_count": np.float32(0), "variance_floor": np.float32(1e-8), "clip": np.float32(10)}
    assert arrays["context"].tolist() == [0.5, -1.0, 2.0] and arrays["kernel_0"].shape == (42, 8)
    obs = np.asarray(jax.random.normal(jax.random.PRNGKey(1), (5, 39)))
    mean = np.asarray(policy.apply(params, jnp.asarray(obs))[0])
    np.testing.assert_allclose(export.numpy_policy(arrays)(obs), mean, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(np.stack([scorer().numpy_policy(arrays)(o) for o in obs]), mean, rtol=1e-5, atol=1e-6)
    restored = export.params_from_named(params, export.named_params(params))
    assert jax.tree.all(jax.tree.map(lambda a, b: bool(jnp.all(a == b)), restored, params))
