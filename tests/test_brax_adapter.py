"""`mjx_maml.brax_adapter.BraxAdapter`: a Brax Env over our tasks that Brax's own PPO can train."""

from __future__ import annotations

import functools
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.envs.wrappers import training as brax_training

import envs
from envs.runtime import install_brax_compat
from mjx_maml.brax_adapter import BraxAdapter
from tests.scripts import load_script


def test_reset_and_step_shapes_under_brax_training_wrappers():
    """Traced only (jax.eval_shape: no MJX compile): single env, then as `ppo.train` wraps it."""
    env = BraxAdapter("reach-v3")
    assert (env.observation_size, env.action_size, env.backend) == (39, 4, "mjx")
    state = jax.eval_shape(env.reset, jax.random.PRNGKey(0))
    assert state.obs.shape == (39,) and state.reward.shape == () and state.done.shape == ()
    stepped = jax.eval_shape(env.step, state, jax.ShapeDtypeStruct((4,), jnp.float32))
    assert stepped.obs.shape == (39,) and set(stepped.metrics) == {"success", "reward"}

    wrapped = brax_training.wrap(env, episode_length=20, action_repeat=1)
    batch = jax.eval_shape(wrapped.reset, jax.ShapeDtypeStruct((3, 2), jnp.uint32))
    assert batch.obs.shape == (3, 39) and batch.done.shape == (3,) and batch.info["steps"].shape == (3,)
    stepped = jax.eval_shape(wrapped.step, batch, jax.ShapeDtypeStruct((3, 4), jnp.float32))
    assert stepped.obs.shape == (3, 39) and stepped.reward.shape == (3,)


def test_the_time_limit_is_a_truncation_under_brax_training_wrappers():
    """Meta-World's 500-step limit reaches Brax's PPO as a truncation (bootstrapped), not a termination:
    the 500th step of `brax.envs.training.wrap` is done with info["truncation"] 1 (it was 0 while the
    adapter passed our env's own done)."""
    length = envs.EPISODE_LENGTH
    wrapped = brax_training.wrap(BraxAdapter("reach-v3"), episode_length=length, action_repeat=1)
    state = jax.jit(wrapped.reset)(jax.random.split(jax.random.PRNGKey(0), 1))
    assert float(state.done[0]) == 0.0
    inner = state.pipeline_state  # both step counters just before the last step
    state = state.replace(info={**state.info, "steps": state.info["steps"] + length - 1},
                          pipeline_state=inner.replace(info={**inner.info, "steps": inner.info["steps"] + length - 1}))
    last = jax.jit(wrapped.step)(state, jnp.zeros((1, 4)))
    assert float(last.done[0]) == 1.0 and float(last.info["truncation"][0]) == 1.0


@pytest.mark.slow
def test_brax_ppo_trains_reach():
    from brax.training.agents.ppo import train as ppo

    install_brax_compat()
    metrics_seen = []
    train = functools.partial(
        ppo.train, num_timesteps=2 * 4 * 8 * 5, episode_length=20, num_envs=4, batch_size=4, num_minibatches=2,
        unroll_length=5, num_updates_per_batch=1, num_evals=2, num_eval_envs=4, seed=0,
        progress_fn=lambda step, metrics: metrics_seen.append(metrics),
    )
    _, params, metrics = train(environment=BraxAdapter("reach-v3"))
    assert metrics_seen and "eval/episode_reward" in metrics
    assert all(np.isfinite(float(v)) for v in metrics.values() if np.ndim(v) == 0)
    assert all(np.all(np.isfinite(x)) for x in jax.tree.leaves(params))


def test_adapter_refuses_an_unknown_impl_before_building():
    with pytest.raises(ValueError, match="impl must be one of 'jax', 'warp', 'auto'; got 'gpu'"):
        BraxAdapter("reach-v3", impl="gpu")


@pytest.mark.parametrize("argv, message", [
    (["--tasks", "reach-v9"], "reach-v9"),
    (["--evals", "1"], "--evals must be >= 2; got 1"),
    (["--num-envs", "3"], "--num-envs must divide --batch-size x --num-minibatches (512 x 32); got 3"),
    (["--reward-scaling", "0"], "--reward-scaling must be > 0; got 0.0"),
    (["--discounting", "1.5"], "--discounting must be in (0, 1]; got 1.5"),
    (["--entropy-cost", "-0.1"], "--entropy-cost must be >= 0 and finite; got -0.1"),
    (["--impl", "gpu"], "got 'gpu'"),
])
def test_brax_ppo_benchmark_refuses_bad_options_before_training(argv, message, tmp_path):
    """benchmarks/brax_ppo.py (issue 18's Brax-PPO rows) checks every option before building anything."""
    script = load_script("benchmarks/brax_ppo.py")
    with pytest.raises((SystemExit, ValueError), match=message.replace("(", r"\(").replace(")", r"\)")):
        script.main([*argv, "--out", str(tmp_path / "ppo.json")])
    assert not (tmp_path / "ppo.json").exists()


def test_brax_ppo_benchmark_warns_when_the_envs_stay_in_lockstep():
    """8 192 envs at the default batch advance 20 steps each per training step (measured not to learn
    push-v3, RESULTS §10): warned, with the most envs that give 80; Playground's 2 048 are not."""
    script = load_script("benchmarks/brax_ppo.py")
    args = lambda n: script.argparse.Namespace(batch_size=512, num_minibatches=32, unroll_length=10, num_envs=n)
    assert script.lockstep_warning(args(2048)) is None
    assert "20 steps per training step" in script.lockstep_warning(args(8192)) and "at most 2048 envs" in script.lockstep_warning(args(8192))


@pytest.mark.slow
def test_brax_ppo_benchmark_records_every_eval_point(tmp_path):
    """A tiny run end to end: each eval point (before training and after it) is in the JSON with its
    env steps and a success rate in [0, 1]."""
    script = load_script("benchmarks/brax_ppo.py")
    out = tmp_path / "ppo.json"
    script.main(["--tasks", "reach-v3", "--num-timesteps", "400", "--evals", "2", "--eval-variants", "2", "--num-envs", "4",
                 "--batch-size", "4", "--num-minibatches", "2", "--unroll-length", "5", "--impl", "jax", "--out", str(out)])
    (family,) = json.loads(out.read_text())["families"]
    steps = [p["env_steps"] for p in family["points"]]
    assert family["family"] == "reach-v3" and steps[0] == 0 and steps[-1] >= 400 and len(steps) == 2
    assert all(0.0 <= p["success"] <= 1.0 for p in family["points"]) and family["train_s"] > 0


TINY = ["--tasks", "reach-v3", "--num-timesteps", "400", "--evals", "3", "--eval-variants", "2", "--num-envs", "4",
        "--batch-size", "4", "--num-minibatches", "2", "--unroll-length", "5", "--impl", "jax"]


def recorded_run(script, tmp_path, points):
    """A results JSON as `brax_ppo.py TINY` writes it, holding `points` for reach-v3."""
    out = tmp_path / "ppo.json"
    args = script.parse_args([*TINY, "--out", str(out)])
    out.write_text(json.dumps({**script.run_settings(args), "command": "brax_ppo.py " + " ".join(TINY), "machine": {},
                               "families": [{"family": "reach-v3", "points": points}]}))
    return out


@pytest.mark.parametrize("extra, message", [
    ([], "already holds eval points (reach-v3): pass --resume"),
    (["--resume"], "--resume continues the run of --out from --checkpoint-dir: give both"),
    (["--resume", "--checkpoint-dir", "CKPT", "--seed", "1"], "was made with other settings (seed: 0 there, 1 here)"),
    (["--resume", "--checkpoint-dir", "CKPT"], "reach-v3 stopped at 200 env steps but its checkpoint"),
])
def test_brax_ppo_benchmark_keeps_a_recorded_run_and_checks_a_resume_before_training(extra, message, tmp_path):
    """An --out with eval points is not overwritten without --resume; a --resume with other settings or
    without the last point's checkpoint is refused, naming what is wrong, before anything is built."""
    script = load_script("benchmarks/brax_ppo.py")
    out = recorded_run(script, tmp_path, [{"env_steps": 0, "success": 0.0, "return": 1.0, "wall_s": 1.0},
                                          {"env_steps": 200, "success": 0.0, "return": 2.0, "wall_s": 2.0}])
    before = out.read_text()
    argv = [*TINY, "--out", str(out), *[str(tmp_path / "ckpt") if a == "CKPT" else a for a in extra]]
    with pytest.raises(SystemExit, match=message.replace("(", r"\(").replace(")", r"\)")):
        script.main(argv)
    assert out.read_text() == before


def test_brax_ppo_benchmark_makes_a_relative_checkpoint_dir_absolute(tmp_path, monkeypatch):
    """orbax (under Brax's checkpointing) refuses to save under a relative path, which stopped the
    twentieth session's first GPU call at its first eval point: --checkpoint-dir is made absolute."""
    monkeypatch.chdir(tmp_path)
    args = load_script("benchmarks/brax_ppo.py").parse_args([*TINY, "--checkpoint-dir", "runs/ckpt"])
    assert args.checkpoint_dir == tmp_path / "runs" / "ckpt"


@pytest.mark.slow
def test_brax_ppo_benchmark_resumes_from_the_last_checkpoint(tmp_path, monkeypatch):
    """A run cut off after its second eval point (as a call killed by its time limit) continues with
    --resume from that point's checkpoint, the only one kept: the restored policy scores what was recorded
    there, and the run ends at the env steps of an uninterrupted one with every point in order."""
    script = load_script("benchmarks/brax_ppo.py")
    monkeypatch.chdir(tmp_path)  # a relative --checkpoint-dir, as the GPU calls pass it (orbax wants absolute)
    out, ckpt = tmp_path / "ppo.json", tmp_path / "ckpt"
    argv = [*TINY, "--out", str(out), "--checkpoint-dir", "ckpt"]
    train = script.ppo.train

    class CutOff(Exception):
        pass

    def cut_after_two_points(**kwargs):
        at_point, seen = kwargs["policy_params_fn"], []

        def record_then_cut(*point):
            at_point(*point)
            seen.append(point[0])
            if len(seen) == 2:
                raise CutOff
        return train(**{**kwargs, "policy_params_fn": record_then_cut})

    with monkeypatch.context() as patched, pytest.raises(CutOff):
        patched.setattr(script.ppo, "train", cut_after_two_points)
        script.main(argv)
    points = json.loads(out.read_text())["families"][0]["points"]
    assert [p["env_steps"] for p in points] == [0, 200]
    assert [p.name for p in (ckpt / "reach-v3").iterdir()] == [f"{200:012d}"]

    script.main([*argv, "--resume"])
    resumed = json.loads(out.read_text())
    (family,) = resumed["families"]
    assert [p["env_steps"] for p in family["points"]] == [0, 200, 400] and family["points"][:2] == points
    (restored,) = family["restored"]
    assert restored["env_steps"] == 200 and restored["success"] == points[1]["success"]
    assert restored["return"] == pytest.approx(points[1]["return"], rel=1e-5)
    assert len(resumed["calls"]) == 2 and family["points"][2]["wall_s"] > points[1]["wall_s"]
    assert [p.name for p in (ckpt / "reach-v3").iterdir()] == [f"{400:012d}"]
    with pytest.raises(SystemExit, match="already holds eval points"):  # done: a rerun without --resume is refused
        script.main(argv)
