"""`mjx_maml.export` (a run's policy as NumPy arrays with its MJX score) and the NumPy forward pass of
scripts/score_in_metaworld.py, on a tiny point-mass run with observation standardisation."""

from __future__ import annotations

import importlib.util
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_maml import export, runs, train
from tests import pointmass  # noqa: F401  (registers test:pointmass2)
from tests.test_evaluate import RUN_ARGS
from tests.test_faults import REPO

GOALS, HORIZON = 3, 12


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "run"
    train.main([*RUN_ARGS, "--normalize-obs", "--out-dir", str(out)])
    return out


@pytest.fixture(scope="module")
def exported(run_dir):
    export.main(["--run-dir", str(run_dir), "--goals", str(GOALS), "--horizon", str(HORIZON)])
    return dict(np.load(run_dir / "policy.npz"))


def scorer():
    spec = importlib.util.spec_from_file_location("score_in_metaworld", REPO / "scripts" / "score_in_metaworld.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_export_holds_the_network_statistics_goals_and_meta(run_dir, exported):
    meta = json.loads(str(exported["meta"]))
    assert meta["format"] == export.FORMAT and meta["task_set"] == "test:pointmass2" and meta["split"] == "test"
    assert meta["hidden_sizes"] == [8] and meta["horizon"] == HORIZON and meta["iteration"] == 2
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


@pytest.mark.parametrize(("args", "message"), [
    (["--goals", "0"], "goals must be in [1, 50]"),
    (["--horizon", "501"], "horizon must be in [1, 500]"),
    (["--out", "policy.json"], "out must name a .npz file"),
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
