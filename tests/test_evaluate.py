"""`mjx_maml.evaluate` end to end on a tiny point-mass run, its statistics and its failure modes."""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import re
import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_maml import adaptation, evaluate, protocols, report, runs, stats, train
from mjx_maml.policy import GaussianMLP
from mjx_maml.rollout import rollout
from tests import pointmass

RUN_ARGS = [
    "--imports", "tests.pointmass", "--task-set", "test:pointmass2", "--iterations", "2", "--checkpoint-every", "1", "--meta-batch-size", "2",
    "--episodes-per-task", "2", "--horizon", "10", "--hidden-sizes", "8", "--cpu-devices", "1",
]
EVAL_ARGS = ["--variants", "3", "--adapt-steps", "2", "--episodes", "2", "--horizon", "12", "--ppo.steps", "1", "3"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A 2-iteration run on the two-family point mass."""
    out = tmp_path_factory.mktemp("run") / "run"
    train.main([*RUN_ARGS, "--out-dir", str(out)])
    return out


@pytest.fixture(scope="module")
def evaluated(run_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("eval")
    evaluate.main(["--run-dir", str(run_dir), "--out-dir", str(out), *EVAL_ARGS])
    return out, json.loads((out / "eval.json").read_text())


def table_cells(markdown: str) -> dict[str, dict[str, str]]:
    """{row label: {column: cell}} of the first markdown table."""
    text = markdown[markdown.index("|"):]
    lines = text.split("\n\n")[0].splitlines()
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    return {cells[0]: dict(zip(header[1:], cells[1:]))
            for cells in ([c.strip() for c in line.strip("|").split("|")] for line in lines[2:])}


def test_end_to_end_outputs_match_eval_json(evaluated):
    out, result = evaluated
    for name in ("eval.json", "table.md", "adaptation.png", "learning_curves.png"):
        assert (out / name).stat().st_size > 0
    assert result["families"] == ["reach", "reach-left"]
    assert result["maml"]["steps"] == [0, 1, 2]
    assert result["ppo"]["steps"] == [0, 1, 2, 3] and result["ppo"]["report_steps"] == [1, 3]
    assert len(result["ppo"]["training"]["return"]) == 3
    for section in ("maml", "ppo"):
        for key in ("success", "return"):
            for family in ("reach", "reach-left", "all"):
                assert len(result[section][key][family]) == len(result[section]["steps"])
                assert all(e["n"] == (6 if family == "all" else 3) for e in result[section][key][family])
        # per variant, family-major: each family's mean success per step is the summary's
        variants = result[section]["per_variant"]
        assert [v["family"] for v in variants] == ["reach"] * 3 + ["reach-left"] * 3
        assert len({tuple(v["rand_vec"]) for v in variants}) == 6 and all(len(v["rand_vec"]) == 6 for v in variants)
        for family, chosen in (("reach", variants[:3]), ("reach-left", variants[3:])):
            for row, e in enumerate(result[section]["success"][family]):
                assert np.mean([v["success"][row] for v in chosen]) == pytest.approx(e["mean"])
            for row, e in enumerate(result[section]["return"][family]):
                assert np.mean([v["return"][row] for v in chosen]) == pytest.approx(e["mean"], rel=1e-4)

    table2 = (out / "table.md").read_text().split("## Table II")[1]
    rows = table_cells(table2)
    assert list(rows) == ["PPO 1 steps", "PPO 3 steps", "MAML-PPO 2 steps"]
    for label, section, step in (("PPO 1 steps", "ppo", 1), ("PPO 3 steps", "ppo", 3), ("MAML-PPO 2 steps", "maml", 2)):
        for family in ("reach", "reach-left"):
            e = report.at_step(result[section], "success", family, step)
            mean, lo, hi = map(float, re.match(r"([\d.]+) \[([\d.]+), ([\d.]+)\]", rows[label][family]).groups())
            assert (mean, lo, hi) == pytest.approx((100 * e["mean"], 100 * e["lo"], 100 * e["hi"]), abs=0.051)

    fig = report.adaptation_figure(result)
    ax_return, ax_success = fig.axes[0], fig.axes[len(result["families"])]  # first family's column
    maml_ret = [e["mean"] for e in result["maml"]["return"]["reach"]]
    np.testing.assert_allclose(ax_return.lines[0].get_ydata(), maml_ret)
    np.testing.assert_allclose(ax_success.lines[0].get_ydata(), [100 * e["mean"] for e in result["maml"]["success"]["reach"]])
    np.testing.assert_allclose(ax_return.lines[1].get_ydata(), [e["mean"] for e in result["ppo"]["return"]["reach"][:3]])

    metrics = report.read_metrics(result["run"]["dir"] + "/metrics.jsonl")
    fig = report.learning_curve_figure(result, metrics)
    np.testing.assert_allclose(fig.axes[0].lines[0].get_ydata(), stats.moving_average([m["post_return"] for m in metrics], 10))
    np.testing.assert_allclose(fig.axes[1].lines[1].get_ydata(), 100 * stats.moving_average(result["ppo"]["training"]["success"], 10))
    assert fig.axes[0].get_xscale() == "log"


def test_baseline_reused_from_an_earlier_evaluation(run_dir, evaluated, tmp_path, capsys):
    earlier_dir, earlier = evaluated
    out = tmp_path / "reuse"
    evaluate.main(["--run-dir", str(run_dir), "--out-dir", str(out), *EVAL_ARGS, "--baseline-from", str(earlier_dir / "eval.json")])
    result = json.loads((out / "eval.json").read_text())
    assert result["ppo"] == earlier["ppo"] and result["maml"] == earlier["maml"]
    assert "ppo_s" not in result["wall_clock"]
    other = [*EVAL_ARGS[:-3], "--ppo.steps", "1", "2", "--baseline-from", str(earlier_dir / "eval.json")]
    err = run_main(["--run-dir", str(run_dir), "--out-dir", str(tmp_path / "bad"), *other], capsys)
    assert "made with other settings (config.ppo differ)" in err
    # PPO's policy is standardised by the checkpoint's observation statistics: another checkpoint differs
    err = run_main(["--run-dir", str(run_dir), "--out-dir", str(tmp_path / "ckpt"), *EVAL_ARGS, "--checkpoint", "1",
                    "--baseline-from", str(earlier_dir / "eval.json")], capsys)
    assert "run.iteration" in err
    # PPO's test episodes were scored over the horizon: a longer test episode differs
    err = run_main(["--run-dir", str(run_dir), "--out-dir", str(tmp_path / "longer"), *EVAL_ARGS, "--test-horizon", "20",
                    "--baseline-from", str(earlier_dir / "eval.json")], capsys)
    assert "made with other settings (test_horizon differ)" in err
    # an eval.json from before PPOConfig.epochs / clip (its PPO ran with the run's 1 epoch, not PPO's 3)
    # and before test_horizon (its test episodes had the horizon's length)
    old = json.loads((earlier_dir / "eval.json").read_text())
    del old["config"]["ppo"]["epochs"], old["config"]["ppo"]["clip"], old["test_horizon"]
    (tmp_path / "old.json").write_text(json.dumps(old))
    err = run_main(["--run-dir", str(run_dir), "--out-dir", str(tmp_path / "old"), *EVAL_ARGS, "--baseline-from",
                    str(tmp_path / "old.json")], capsys)
    assert "made with other settings (config.ppo differ)" in err
    evaluate.main(["--run-dir", str(run_dir), "--out-dir", str(tmp_path / "old-ok"), *EVAL_ARGS, "--ppo.epochs", "1",
                   "--baseline-from", str(tmp_path / "old.json")])


def test_ppo_baseline_on_fewer_variants(run_dir, tmp_path):
    out = tmp_path / "few"
    evaluate.main(["--run-dir", str(run_dir), "--out-dir", str(out), *EVAL_ARGS, "--ppo.variants", "2"])
    result = json.loads((out / "eval.json").read_text())
    assert result["variants_per_family"] == 3 and result["ppo_variants_per_family"] == 2
    assert all(e["n"] == 2 for e in result["ppo"]["success"]["reach"])
    assert all(e["n"] == 3 for e in result["maml"]["success"]["reach"])


def test_a_chunked_baseline_stops_at_its_time_budget_and_resumes_bit_for_bit(run_dir, evaluated, tmp_path, capsys):
    """--ppo.chunk 2 runs PPO's 3 updates (4 scan steps) in two compiled calls. Under a budget that the
    first chunk exhausts, the call stops after it (eval.json: the meta-learner's results, "complete":
    false; the baseline's state in ppo_progress.npz) and --resume finishes it: the same eval.json as an
    uninterrupted chunked evaluation, and the unchunked baseline's numbers up to float rounding. A
    resume takes the options it is not given from the stopped evaluation's eval.json."""
    chunked = [*EVAL_ARGS, "--ppo.chunk", "2"]
    whole = tmp_path / "whole"
    evaluate.main(["--run-dir", str(run_dir), "--out-dir", str(whole), *chunked])
    reference = json.loads((whole / "eval.json").read_text())
    assert not (whole / evaluate.PPO_PROGRESS).exists()
    out = tmp_path / "budgeted"
    capsys.readouterr()
    evaluate.main(["--run-dir", str(run_dir), "--out-dir", str(out), *chunked, "--time-budget", "1e-6"])
    assert "stopped at the time budget (1e-06 s): PPO baseline at update 2 of 3; continue with --resume" in capsys.readouterr().out
    stopped = json.loads((out / "eval.json").read_text())
    assert not stopped["complete"] and "ppo" not in stopped and stopped["maml"] == reference["maml"]
    assert stopped["ppo_progress"]["updates_done"] == 2 and (out / evaluate.PPO_PROGRESS).exists()
    # what the stopped baseline has measured is final: the counts evaluated and the updates done so far
    progress, full = stopped["ppo_progress"], reference["ppo"]
    assert progress["steps"] == [0, 1] and progress["report_steps"] == [1]
    for key in ("success", "return"):
        assert progress[key] == {f: v[:2] for f, v in full[key].items()}
    for key in ("env_steps", "return", "success"):
        assert progress["training"][key] == full["training"][key][:2]
    for f in stopped["families"]:
        assert progress["training"]["by_family"][f] == {k: v[:2] for k, v in full["training"]["by_family"][f].items()}
    np.testing.assert_allclose(np.mean([progress["training"]["by_family"][f]["return"] for f in stopped["families"]], 0),
                               progress["training"]["return"], rtol=1e-6)
    table = (out / "table.md").read_text()
    assert "PPO 1 steps" in table_cells(table[table.index("## Table II"):]) and "It stopped at update 2 of 3" in table
    # a resume with other settings is refused, naming them, and leaves the stopped evaluation as it was
    err = run_main(["--run-dir", str(run_dir), "--out-dir", str(out), *chunked[:-4], "--ppo.steps", "1", "4",
                    "--ppo.chunk", "2", "--resume"], capsys)
    assert "--resume with settings that differ from the evaluation in" in err and "config.ppo.steps: saved [1, 3], now [1, 4]" in err
    assert json.loads((out / "eval.json").read_text()) == stopped
    # the resume names only the run, its output dir and its budget: the rest is the saved evaluation's
    evaluate.main(["--run-dir", str(run_dir), "--out-dir", str(out), "--time-budget", "1e-6", "--resume"])
    resumed = json.loads((out / "eval.json").read_text())
    assert resumed["complete"] and "ppo_progress" not in resumed and not (out / evaluate.PPO_PROGRESS).exists()
    for key in ("maml", "ppo"):
        assert resumed[key] == reference[key]
    unchunked = evaluated[1]["ppo"]["training"]
    np.testing.assert_allclose(resumed["ppo"]["training"]["return"], unchunked["return"], rtol=1e-4)
    # resuming a complete evaluation does nothing
    capsys.readouterr()
    evaluate.main(["--run-dir", str(run_dir), "--out-dir", str(out), *chunked, "--resume"])
    assert "nothing to do: the evaluation in" in capsys.readouterr().err
    assert json.loads((out / "eval.json").read_text()) == resumed
    assert "--resume: no evaluation to continue in" in run_main(
        ["--run-dir", str(run_dir), "--out-dir", str(tmp_path / "none"), *chunked, "--resume"], capsys)


def test_an_evaluation_saved_before_a_run_setting_existed_is_resumed(evaluated, tmp_path):
    """eval.json and PPO progress written before `maml.inner_clip` existed (runs then clipped the inner
    surrogate at `clip`), and before `maml.inner_max_kl` and the evaluation's `inner_max_kl`, name the
    settings of an evaluation of that run now, which has inner_clip = clip and no caps
    (`runs.upgraded`, `evaluate.ADDED_CONFIG`); not those of a run with another inner clip."""
    now = copy.deepcopy(evaluated[1])
    clip = now["run"]["maml"]["clip"]
    now["run"]["maml"]["inner_clip"] = clip
    old = copy.deepcopy(now)
    del old["run"]["maml"]["inner_clip"], old["run"]["maml"]["inner_max_kl"], old["config"]["inner_max_kl"]
    old_view = evaluate.settings_view(old)
    for added in (old_view["run"]["maml"], old_view["config"]):  # the fingerprint as it was written
        del added["inner_max_kl"]
    del old_view["run"]["maml"]["inner_clip"]
    fingerprint = json.dumps(old_view, sort_keys=True)
    assert evaluate.same_settings(fingerprint, json.dumps(evaluate.settings_view(now), sort_keys=True))
    other = copy.deepcopy(now)
    other["run"]["maml"]["inner_clip"] = 0.0
    assert not evaluate.same_settings(fingerprint, json.dumps(evaluate.settings_view(other), sort_keys=True))
    (tmp_path / "eval.json").write_text(json.dumps(old))
    assert evaluate.resumed_result(tmp_path, now) == old
    with pytest.raises(ValueError, match=rf"run\.maml\.inner_clip: saved {clip}, now 0\.0"):
        evaluate.resumed_result(tmp_path, other)


def test_run_dir_without_metrics_is_evaluated(run_dir, tmp_path):
    """A run dir holding only config.json and checkpoints/ (copied without its metrics.jsonl) is
    evaluated in full; Fig. 4, with neither training metrics nor a baseline to draw, is left out."""
    bare = tmp_path / "bare"
    bare.mkdir()
    shutil.copy(run_dir / "config.json", bare)
    shutil.copytree(run_dir / "checkpoints", bare / "checkpoints")
    out = tmp_path / "out"
    evaluate.main(["--run-dir", str(bare), "--out-dir", str(out), *EVAL_ARGS, "--no-baseline"])
    assert sorted(p.name for p in out.iterdir()) == ["adaptation.png", "eval.json", "table.md"]
    assert json.loads((out / "eval.json").read_text())["complete"]
    assert report.read_metrics(bare / "metrics.jsonl") == []


@pytest.mark.parametrize("option, value", [("inner_lr_scale", 3.0), ("inner_max_kl", 1e-4)])
def test_the_step_ablations_change_the_adaptation_only(run_dir, evaluated, tmp_path, option, value):
    """--inner-lr-scale and --inner-max-kl reach the meta-learner's updates: before adaptation (k = 0)
    the same episodes, after it other params; eval.json records the setting."""
    _, default = evaluated
    out = tmp_path / "scaled"
    evaluate.main(["--run-dir", str(run_dir), "--out-dir", str(out), *EVAL_ARGS, "--no-baseline",
                   "--" + option.replace("_", "-"), str(value)])
    result = json.loads((out / "eval.json").read_text())
    assert result["config"][option] == value
    returns = [[v["return"] for v in r["maml"]["per_variant"]] for r in (default, result)]
    np.testing.assert_allclose([r[0] for r in returns[0]], [r[0] for r in returns[1]], rtol=1e-5)
    assert not np.allclose([r[1:] for r in returns[0]], [r[1:] for r in returns[1]])


def test_train_split_adapts_on_the_training_variants(run_dir, tmp_path):
    """--split train plans the run's training families and their variants (drawn as training samples
    them, not the test split's), and eval.json's rows are those families."""
    config = evaluate.EvalConfig(run_dir=run_dir, split="train", variants=2, adapt_steps=1, episodes=2, horizon=12,
                                 baseline=False)
    run = runs.load_run(run_dir)
    plan = evaluate.make_plan(config, run)
    assert plan.families == tuple(run.task_set.train_families)
    expected = run.task_set.sample(jax.random.PRNGKey(config.seed), "train", 2)
    assert jax.tree.all(jax.tree.map(lambda a, b: bool((a == b).all()), plan.tasks, expected))
    test_plan = evaluate.make_plan(dataclasses.replace(config, split="test"), run)
    assert not jax.tree.all(jax.tree.map(lambda a, b: bool((a == b).all()), plan.tasks, test_plan.tasks))
    result = evaluate.evaluate(dataclasses.replace(config, out_dir=tmp_path / "eval"))
    assert set(result["maml"]["success"]) == {*run.task_set.train_families, "all"}
    assert result["config"]["impl"] == "auto" and result["impl"] == "jax"  # the physics used, resolved
    assert f"on {len(plan.families)} train families, success over all" in evaluate.summary_line(result, tmp_path)


def test_metaworld_protocol(run_dir, tmp_path):
    out = tmp_path / "mw"
    evaluate.main([
        "--run-dir", str(run_dir), "--out-dir", str(out), "--protocol", "metaworld", "--no-baseline", "--horizon", "12",
        "--metaworld.num-evals", "2", "--metaworld.meta-batch-size", "4", "--metaworld.total-tasks-per-cls", "8",
        "--metaworld.adaptation-episodes", "2",
    ])
    result = json.loads((out / "eval.json").read_text())
    assert result["variants_per_family"] == 4  # 2 rounds x 2 sub-envs per family
    assert result["maml"]["steps"] == [0, 1] and "ppo" not in result
    assert all(e["n"] == 2 and e["method"] == "student-t" for e in result["maml"]["success"]["all"])
    assert list(table_cells((out / "table.md").read_text().split("## Table II")[1])) == ["MAML-PPO 1 steps"]


def test_metaworld_indices_deal_goals_like_metaworld():
    protocol = protocols.MetaWorldProtocol(num_evals=4, meta_batch_size=4, total_tasks_per_cls=8)
    index = protocols.metaworld_indices(np.random.default_rng(0), 2, protocol, 50).reshape(2, 4, 2)
    for f in range(2):
        for j in range(2):  # sub-env j cycles through goals j::2 of the first 8, each once per pass
            assert sorted(index[f, :, j]) == list(range(j, 8, 2))
    with pytest.raises(ValueError, match="meta_batch_size 3 must divide over the 2 test families"):
        protocols.metaworld_indices(np.random.default_rng(0), 2, protocols.MetaWorldProtocol(meta_batch_size=3), 50)


def test_wilson_interval_known_values():
    assert stats.wilson_interval(0, 10) == pytest.approx((0.0, 0.27753), abs=1e-5)
    assert stats.wilson_interval(5, 10) == pytest.approx((0.23659, 0.76341), abs=1e-5)
    assert stats.wilson_interval(10, 10) == pytest.approx((0.72247, 1.0), abs=1e-5)
    e = stats.rate_estimate(np.array([1, 0, 1, 1]))
    assert (e.mean, e.n, e.method) == (0.75, 4, "wilson") and e.lo < 0.75 < e.hi
    with pytest.raises(ValueError, match="0/1 values"):
        stats.rate_estimate(np.array([0.5]))
    with pytest.raises(ValueError, match="successes=3, n=2"):
        stats.wilson_interval(3, 2)


def test_student_t_interval():
    e = stats.mean_estimate(np.array([1.0, 2.0, 3.0]))
    half = 4.302653 * 1.0 / math.sqrt(3)  # t_{0.975, 2} * s / sqrt(n)
    assert (e.mean, e.lo, e.hi) == pytest.approx((2.0, 2.0 - half, 2.0 + half), abs=1e-5)
    single = stats.mean_estimate(np.array([4.0])).to_json()
    assert single["mean"] == 4.0 and single["lo"] is None and single["hi"] is None
    with pytest.raises(ValueError, match="finite"):
        stats.mean_estimate(np.array([np.nan]))


def test_metaworld_counted_episodes_and_moving_average():
    # sub-env 1 succeeds after 2 steps: its episodes end at 2, 4, 6, before sub-env 0's first (at 7)
    assert stats.metaworld_counted_episodes(np.array([7, 2]), 3)[0].tolist() == [1, 1, 1]
    # ties go to the lower sub-env index: ends 3 (j=0), 3 (j=1), 6 (j=0)
    sub_env, end = stats.metaworld_counted_episodes(np.array([3, 3]), 3)
    assert sub_env.tolist() == [0, 1, 0] and end.tolist() == [3, 3, 6]
    np.testing.assert_allclose(stats.moving_average(np.array([1.0, 3.0, 5.0, 7.0]), 2), [1.0, 2.0, 4.0, 6.0])


def tiny_setup(n_per_family=2, episodes=2, horizon=8):
    task_set = pointmass.make_task_set(("reach", "reach-left"), 0)
    families = task_set.test_families
    env, eval_env = task_set.make_env(families, n_per_family * episodes), task_set.make_env(families, n_per_family)
    tasks = task_set.sample(jax.random.PRNGKey(0), "test", n_per_family)
    policy = GaussianMLP(env.action_size, (8,))
    params = policy.init(jax.random.PRNGKey(1), jnp.zeros((env.observation_size,)))
    n = 2 * n_per_family
    return env, eval_env, tasks, policy, jax.tree.map(lambda x: jnp.broadcast_to(x, (n,) + x.shape), params), horizon


def test_evaluation_episodes_take_the_mean_action():
    env, eval_env, tasks, policy, params, horizon = tiny_setup()
    keys = jax.random.split(jax.random.PRNGKey(3), 4)
    traj = rollout(eval_env, policy.apply, params, tasks, keys, horizon, deterministic=True)
    mean, _ = jax.vmap(policy.apply)(params, traj.obs)
    np.testing.assert_allclose(traj.action, mean, rtol=1e-5, atol=1e-7)  # same op, compiled elsewhere
    other = rollout(eval_env, policy.apply, params, tasks, jax.random.split(jax.random.PRNGKey(4), 4), horizon, deterministic=True)
    np.testing.assert_array_equal(traj.reward, other.reward)


def test_every_update_gets_fresh_rollouts_and_step_zero_is_deterministic():
    env, eval_env, tasks, policy, params, horizon = tiny_setup()

    def identity(p, o, traj, adv):
        return p, o

    def curve(seed):
        return adaptation.update_curve(env, eval_env, policy.apply, identity, lambda obs, r, success: r, params, (), tasks,
                                       jax.random.PRNGKey(seed), 3, horizon)

    a, b = curve(0), curve(1)
    # params never change: every evaluation equals the first, for any rollout key
    for c in (a, b):
        np.testing.assert_array_equal(c.eval_return, np.broadcast_to(a.eval_return[0], c.eval_return.shape))
    # the same params collect different (fresh) data at every step
    assert a.data_return.shape == (3, 4)
    assert len({tuple(np.asarray(row).round(6)) for row in a.data_return}) == 3


def test_evaluating_only_some_steps_gives_those_rows_of_the_full_curve():
    env, eval_env, tasks, policy, params, horizon = tiny_setup()

    def nudge(p, o, traj, adv):  # params change every update, so every row differs
        return jax.tree.map(lambda x: x + 0.1 * traj.reward.mean(), p), o

    def curve(eval_steps):
        return adaptation.update_curve(env, eval_env, policy.apply, nudge, lambda obs, r, success: r, params, (), tasks,
                                       jax.random.PRNGKey(0), 3, horizon, eval_steps)

    full, some = curve(None), curve((3, 1))
    assert full.eval_steps == (0, 1, 2, 3) and some.eval_steps == (1, 3)
    np.testing.assert_allclose(some.eval_return, full.eval_return[np.array([1, 3])], rtol=1e-6)
    np.testing.assert_array_equal(some.data_return, full.data_return)
    with pytest.raises(ValueError, match=r"eval_steps \(4,\) must lie in \[0, 3\]"):
        curve((4,))


def test_the_test_episode_has_its_own_horizon_and_the_updates_keep_theirs():
    env, eval_env, tasks, policy, params, horizon = tiny_setup()

    def nudge(p, o, traj, adv):
        return jax.tree.map(lambda x: x + 0.1 * traj.reward.mean(), p), o

    def curve(eval_horizon):
        return adaptation.update_curve(env, eval_env, policy.apply, nudge, lambda obs, r, success: r, params, (), tasks,
                                       jax.random.PRNGKey(0), 2, horizon, None, eval_horizon)

    same, longer = curve(0), curve(2 * horizon)
    np.testing.assert_array_equal(longer.data_return, same.data_return)  # the updates' episodes are unchanged
    keys = jax.random.split(jax.random.PRNGKey(0), 4)
    for steps, c in ((horizon, same), (2 * horizon, longer)):
        episode = rollout(eval_env, policy.apply, params, tasks, keys, steps, deterministic=True)
        np.testing.assert_allclose(c.eval_return[0], episode.reward.sum(-1).reshape(-1), rtol=1e-5)
    assert not np.allclose(longer.eval_return, same.eval_return)


def test_maml_adaptation_uses_the_rollouts_and_step_zero_ignores_the_key(run_dir):
    run = runs.load_run(run_dir)
    config = evaluate.EvalConfig(run_dir=run_dir, variants=2, adapt_steps=2, episodes=2, horizon=8)
    plan = evaluate.make_plan(config, run)
    families = run.task_set.test_families
    env, eval_env = run.task_set.make_env(families, 4), run.task_set.make_env(families, 2)
    a = evaluate.maml_curve(run, env, eval_env, plan, jax.random.PRNGKey(0))
    b = evaluate.maml_curve(run, env, eval_env, plan, jax.random.PRNGKey(1))
    np.testing.assert_array_equal(a.eval_return[0], b.eval_return[0])
    assert not np.array_equal(a.eval_return[1:], b.eval_return[1:])


def run_main(argv, capsys) -> str:
    with pytest.raises(SystemExit) as exc:
        evaluate.main(argv)
    assert exc.value.code == 2
    return capsys.readouterr().err


@pytest.mark.parametrize(
    "args, message",
    [
        (["--adapt-steps", "-1"], "adapt_steps (K) must be an integer >= 0; got -1"),
        (["--variants", "0"], "variants (N) must be a positive integer; got 0"),
        (["--report-steps", "7"], r"report_steps [7] outside [0, 5]"),
        (["--protocol", "metaworld", "--metaworld.num-evals", "0"], "metaworld.num_evals must be a positive integer; got 0"),
        (["--test-horizon", "-1"], "test_horizon must be >= 0 (0: the horizon); got -1"),
        (["--ppo.lr", "0"], "ppo.lr must be > 0; got 0.0"),
        (["--inner-lr-scale", "0"], "inner_lr_scale must be > 0 (1: the run's); got 0.0"),
        (["--inner-max-kl", "-0.5"], "inner_max_kl must be >= 0 (0: uncapped); got -0.5"),
        (["--ppo.variants", "-1"], "ppo.variants must be >= 0 (0: all); got -1"),
        (["--ppo.epochs", "0"], "ppo.epochs must be an integer >= 1; got 0"),
        (["--ppo.clip", "1.5"], "ppo.clip must be in (0, 1); got 1.5"),
        (["--protocol", "metaworld", "--ppo.variants", "2"], "ppo.variants must be 0 under 'metaworld'; got 2"),
        (["--protocol", "metaworld", "--episodes", "4"], "episodes must be 0 under 'metaworld'"),
        (["--protocol", "metaworld", "--split", "train"], "split must be 'test' under 'metaworld'"),
        (["--ppo.chunk", "-1"], "ppo.chunk must be an integer >= 0 (0: one call); got -1"),
        (["--time-budget", "-1"], "time_budget must be >= 0 seconds (0: none); got -1.0"),
        (["--time-budget", "60"], "time_budget 60 s needs --ppo.chunk N > 0"),
        (["--time-budget", "60", "--ppo.chunk", "5", "--no-baseline"], "time_budget 60 s needs --ppo.chunk N > 0"),
    ],
)
def test_bad_config_values_are_named(args, message, tmp_path, capsys):
    assert message in run_main(["--run-dir", str(tmp_path), *args], capsys)


def test_a_test_episode_longer_than_the_env_is_refused(run_dir, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(evaluate, "maml_curve", lambda *args, **kwargs: pytest.fail("computed before refusing"))
    err = run_main(["--run-dir", str(run_dir), "--out-dir", str(tmp_path / "e"), *EVAL_ARGS, "--test-horizon", "501"], capsys)
    assert "test_horizon 501 exceeds the env's episode_length 500" in err


def test_missing_run_dir(tmp_path, capsys):
    assert f"run dir {tmp_path / 'nope'} does not exist" in run_main(["--run-dir", str(tmp_path / "nope")], capsys)
    assert "config.json is missing" in run_main(["--run-dir", str(tmp_path)], capsys)


def test_corrupt_checkpoint(run_dir, tmp_path, capsys):
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy, ignore=shutil.ignore_patterns("eval"))
    for path in (copy / "checkpoints" / "2").rglob("*"):
        if path.is_file():
            path.write_bytes(b"garbage")
    err = run_main(["--run-dir", str(copy), *EVAL_ARGS], capsys)
    assert f"evaluate {copy}: checkpoint {copy / 'checkpoints' / '2'} is corrupt or incompatible" in err


def test_training_summary_tables_are_the_metrics_block_means(run_dir, capsys):
    from mjx_maml import training_summary

    records = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    training_summary.main(["--run-dir", str(run_dir), "--block", "2"])
    out = capsys.readouterr().out
    diagnostics, families = (table_cells(part) for part in out.split("Post-adaptation success per meta-training family:"))
    assert list(diagnostics) == ["1-2"]
    row = diagnostics["1-2"]
    assert float(row["post success"]) == pytest.approx(np.mean([r["post_success"] for r in records]), abs=5e-4)
    assert float(row["inner KL"]) == pytest.approx(np.mean([r["inner_kl"] for r in records]), rel=0.06)
    assert float(row["env steps (M)"]) == pytest.approx(records[-1]["env_steps"] / 1e6, abs=5e-3)
    logged = sorted(k.split("/", 1)[1] for k in records[0] if k.startswith(training_summary.FAMILY_PREFIX))
    assert len(logged) == 2 and sorted(families["1-2"]) == logged
    training_summary.main(["--run-dir", str(run_dir), "--block", "1"])
    assert list(table_cells(capsys.readouterr().out)) == ["1-1", "2-2"]


def test_training_summary_refuses_a_run_without_metrics(tmp_path, capsys):
    from mjx_maml import training_summary

    def error(argv):
        with pytest.raises(SystemExit) as exc:
            training_summary.main(argv)
        assert exc.value.code == 2
        return " ".join(capsys.readouterr().err.replace("│", " ").split())  # tyro's box wraps a parse error

    assert "metrics.jsonl' does not exist" in error(["--run-dir", str(tmp_path)])
    (tmp_path / "metrics.jsonl").write_text('{"iteration": 1}\n{"iteration": \n')
    assert "metrics.jsonl' line 2 is not JSON" in error(["--run-dir", str(tmp_path)])
    assert "block must be a positive integer (iterations per row); got 0" in error(["--run-dir", str(tmp_path), "--block", "0"])
