"""`envs.render` (frames of state stacks, cameras, per-env fixtures, the GL backend), the adaptation and
rollout pieces `python -m mjx_maml.render` adds, its video files, and the command end to end on a tiny
reach-v3 run.

Tests that draw need an OpenGL context: they skip, saying why, where none can be created (probed in a
subprocess, since a failed context can abort the process). The envs' states come from one compiled
VectorEnv reset shared by the module; the command's run is one 1-iteration ML1:reach-v3 run.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
import pytest

import envs
from envs.render import MAX_SIZE, cameras, check_view
from mjx_maml import render, runs, train, video
from mjx_maml.adaptation import adapt, update_curve
from mjx_maml.agents.maml_config import MAMLConfig
from mjx_maml.rollout import rollout, rollout_with_states
from tests.test_evaluate import tiny_setup
from tests.test_faults import exit_code, must_not_run

REPO = Path(__file__).resolve().parents[1]
W, H = 96, 72
FAMILIES = ("reach-v3", "drawer-close-v3")
GL_PROBE = ("import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\".1\"/></worldbody></mujoco>'); "
            "d = mujoco.MjData(m); mujoco.mj_forward(m, d); r = mujoco.Renderer(m, 8, 8); r.update_scene(d); "
            "print(r.render().shape)")


def python(code: str, **env_changes) -> subprocess.CompletedProcess:
    """Runs `code` in a fresh interpreter in the repo, with the environment changed (None: unset)."""
    env = {k: v for k, v in {**os.environ, **env_changes}.items() if v is not None}
    return subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def gl():
    """Skips unless mujoco can create an OpenGL context with MUJOCO_GL (egl where unset)."""
    backend = os.environ.get("MUJOCO_GL", "egl")
    probe = python(GL_PROBE, MUJOCO_GL=backend)
    if probe.returncode:
        reason = (probe.stderr.strip().splitlines() or ["no message"])[-1]
        pytest.skip(f"no OpenGL context with MUJOCO_GL={backend} on this machine: {reason}")


@pytest.fixture(scope="module")
def vector():
    """A VectorEnv of reach and drawer-close, 2 envs each (different goals / drawer positions), reset."""
    vec = envs.VectorEnv(FAMILIES, 2)
    tasks = envs.sample_tasks(jax.random.PRNGKey(3), FAMILIES, 2, goal_observable=True)
    return vec, jax.device_get(jax.jit(vec.reset)(jax.random.PRNGKey(0), tasks))


def stack(states, n: int):
    """`n` copies of a state tree along a new leading axis."""
    return jax.tree.map(lambda x: np.stack([np.asarray(x)] * n), states)


def first(states):
    return jax.tree.map(lambda x: x[0], states)


# ------------------------------------------------------------------------------------------- envs.render
def test_family_frames_have_the_states_leading_axes_and_follow_the_arm(gl, vector):
    vec, state = vector
    reach, states = vec.envs[0], state.data[0]  # leading axis (2,): two reach envs
    one = envs.render(reach, first(states), "corner3", W, H)
    assert one.shape == (H, W, 3) and one.dtype == np.uint8 and one.std() > 0

    moving = stack(first(states), 3)  # (T,) = 3 states whose base joint turns 0.0, 0.3, 0.6 rad
    joint = reach.qpos_address("right_j0")
    moving = moving.replace(data=moving.data.replace(qpos=moving.data.qpos.copy()))
    moving.data.qpos[:, joint] += np.array([0.0, 0.3, 0.6])
    frames = envs.render(reach, moving, "corner3", W, H)
    assert frames.shape == (3, H, W, 3) and frames.dtype == np.uint8
    np.testing.assert_array_equal(frames[0], one)
    assert (frames[1] != frames[0]).any(axis=-1).sum() > 20 and (frames[2] != frames[1]).any(axis=-1).sum() > 20

    grid = envs.render(reach, stack(states, 3), "corner3", W, H)  # (T, B) = (3, 2)
    assert grid.shape == (3, 2, H, W, 3)
    np.testing.assert_array_equal(grid[2, 0], one)
    assert (grid[0, 1] != grid[0, 0]).any()  # the other env's goal sits elsewhere


def test_each_envs_own_fixture_placement_is_drawn(gl, vector):
    vec, state = vector
    drawer, states = vec.envs[1], state.data[1]
    body = drawer.mj_model.body("drawer").id
    assert not np.allclose(states.info["body_pos"][0, body], states.info["body_pos"][1, body])
    model_body_pos = drawer.mj_model.body_pos.copy()
    frames = envs.render(drawer, states, "corner3", W, H, goal=False)
    assert (frames[0] != frames[1]).any(axis=-1).sum() > 20
    # the same state with only the other env's body_pos draws the other env's drawer
    moved = first(states)
    moved = moved.replace(info={**moved.info, "body_pos": states.info["body_pos"][1]})
    np.testing.assert_array_equal(states.data.qpos[0], states.data.qpos[1])  # so body_pos is the only difference
    np.testing.assert_array_equal(envs.render(drawer, moved, "corner3", W, H, goal=False), frames[1])
    np.testing.assert_array_equal(drawer.mj_model.body_pos, model_body_pos)  # the env's model is left as it was


def test_the_goal_marker_sits_at_target_pos(gl, vector):
    vec, state = vector
    reach, one = vec.envs[0], first(state.data[0])

    def green(frame):  # (H, W) mask of the marker's green
        r, g, b = np.moveaxis(frame.astype(int), -1, 0)
        return (g > r + 50) & (g > b + 50)

    assert not green(envs.render(reach, one, "topview", 2 * W, 2 * H, goal=False)).any()
    marker = green(envs.render(reach, one, "topview", 2 * W, 2 * H))
    assert marker.sum() >= 4
    # topview looks straight down from (0, 0.5, 1.5), image x along world x: the goal 10 cm further +x
    # moves the marker right
    episode = {**one.info["episode"], "target_pos": one.info["episode"]["target_pos"] + np.array([0.1, 0.0, 0.0])}
    moved = green(envs.render(reach, one.replace(info={**one.info, "episode": episode}), "topview", 2 * W, 2 * H))
    assert np.nonzero(moved)[1].mean() > np.nonzero(marker)[1].mean() + 5


def test_a_vector_env_batch_is_drawn_in_batch_order(gl, vector):
    vec, state = vector
    frames = envs.render(vec, state, "topview", W, H)
    assert frames.shape == (4, H, W, 3)
    np.testing.assert_array_equal(frames[:2], envs.render(vec.envs[0], state.data[0], "topview", W, H))
    np.testing.assert_array_equal(frames[2:], envs.render(vec.envs[1], state.data[1], "topview", W, H))
    over_time = envs.render(vec, stack(state, 2), "topview", W, H)
    assert over_time.shape == (2, 4, H, W, 3)
    np.testing.assert_array_equal(over_time[1], frames)


def test_every_camera_draws_and_the_command_lists_them(gl, vector):
    vec, state = vector
    assert cameras(vec) == render.CAMERAS == (*envs.scene.CAMERAS, "default")
    views = [envs.render(vec.envs[0], first(state.data[0]), name, 32, 24) for name in render.CAMERAS]
    assert len({v.tobytes() for v in views}) == len(views)  # seven different views


def test_bad_camera_size_and_states_are_named(vector):
    vec, state = vector
    reach = vec.envs[0]
    with pytest.raises(ValueError, match="unknown camera 'side'; allowed: topview, corner, corner2, corner3, "
                                         "behindGripper, gripperPOV, default"):
        envs.render(reach, state.data[0], camera="side")
    for bad in (0, MAX_SIZE + 1, 2.5, True):
        with pytest.raises(ValueError, match=rf"width must be an integer number of pixels in \[1, {MAX_SIZE}\]; got {bad!r}"):
            check_view(vec, "corner", bad, 48)
    with pytest.raises(ValueError, match=r"height must be .* got -3"):
        envs.render(vec, state, height=-3)
    with pytest.raises(ValueError, match="states of reach-v3 must be an envs.State with data.qpos"):
        envs.render(reach, {"qpos": np.zeros(9)})
    short = state.data[0].replace(data=state.data[0].data.replace(qvel=np.zeros((2, 3))))
    with pytest.raises(ValueError, match=r"reach-v3 state's qvel has shape \(2, 3\); expected \(\*leading, \d+\) with the leading axes \(2,\)"):
        envs.render(reach, short)
    with pytest.raises(ValueError, match="a VectorEnv state holds one State per family in .data"):
        envs.render(vec, state.data[0])
    with pytest.raises(ValueError, match=r"drawer-close-v3's states in the VectorEnv have leading axes \(\); expected \(\.\.\., 2\)"):
        envs.render(vec, state.replace(data=(state.data[0], first(state.data[1]))))
    with pytest.raises(TypeError, match="got PointMass"):
        from tests import pointmass

        envs.render(pointmass.make_task_set(("reach",), 0).make_env(("reach",), 1), state)


def test_gl_backend_is_egl_unless_mujoco_gl_is_set(gl):
    code = ("import envs, mujoco; from envs.render import select_gl_backend; from mujoco.rendering.classic import gl_context; "
            "print(select_gl_backend(), gl_context.GLContext.__module__)")
    unset = python(code + f"; {GL_PROBE}", MUJOCO_GL=None)  # mujoco is imported (by envs) before MUJOCO_GL is set
    assert unset.returncode == 0 and unset.stdout.split() == ["egl", "mujoco.egl", "(8,", "8,", "3)"], unset.stderr[-2000:]
    kept = python(code, MUJOCO_GL="glfw")  # no context is made: glfw needs a display
    assert kept.returncode == 0 and kept.stdout.split() == ["glfw", "mujoco.glfw"], kept.stderr[-2000:]


# ------------------------------------------------------------------------------- adaptation and rollout pieces
def test_adapt_returns_the_params_update_curve_measures_after_k_updates():
    env, eval_env, tasks, policy, params, horizon = tiny_setup()
    def advantage(obs, reward, success):
        return reward


    def nudge(p, o, traj, adv):  # params change with every update's (fresh) data
        return jax.tree.map(lambda x: x + 0.1 * traj.reward.mean(), p), o

    rng = jax.random.PRNGKey(5)
    curve = update_curve(env, eval_env, policy.apply, nudge, advantage, params, (), tasks, rng, 3, horizon, (0, 3))
    phi = adapt(env, policy.apply, nudge, advantage, params, (), tasks, rng, 3, horizon)
    keys = jax.random.split(jax.random.PRNGKey(0), 4)
    after = rollout(eval_env, policy.apply, phi, tasks, keys, horizon, deterministic=True).reward.sum(-1)[:, 0]
    np.testing.assert_allclose(after, curve.eval_return[1], rtol=1e-5)
    assert not np.allclose(curve.eval_return[0], curve.eval_return[1])  # the updates did change the episode
    unchanged = adapt(env, policy.apply, nudge, advantage, params, (), tasks, rng, 0, horizon)
    jax.tree.map(np.testing.assert_array_equal, unchanged, params)


def test_rollout_with_states_keeps_the_reset_and_every_step():
    _, eval_env, tasks, policy, params, horizon = tiny_setup()
    keys = jax.random.split(jax.random.PRNGKey(2), 4)
    traj, states = rollout_with_states(eval_env, policy.apply, params, tasks, keys, horizon, deterministic=True)
    plain = rollout(eval_env, policy.apply, params, tasks, keys, horizon, deterministic=True)
    jax.tree.map(np.testing.assert_array_equal, traj, plain)
    assert states.obs.shape == (horizon + 1, 4, 39)
    np.testing.assert_array_equal(states.obs[:-1], np.moveaxis(traj.obs[:, 0], 1, 0))  # obs before each step
    np.testing.assert_array_equal(states.reward[1:], np.moveaxis(traj.reward[:, 0], 1, 0))  # reward of each step
    np.testing.assert_array_equal(states.obs[0], eval_env.reset(keys[0], tasks).obs)


# --------------------------------------------------------------------------------------------- video files
def test_gif_and_mp4_hold_the_frames(tmp_path, monkeypatch):
    frames = np.random.default_rng(0).integers(0, 255, (5, 23, 31, 3), dtype=np.uint8)
    frames[:, :, :16] = 200  # a flat half that the codecs keep close
    video.write_gif(tmp_path / "a.gif", frames, fps=20)
    from PIL import Image

    gif = Image.open(tmp_path / "a.gif")
    assert (gif.n_frames, gif.size, gif.info["duration"], gif.info["loop"]) == (5, (31, 23), 50, 0)
    with pytest.raises(ValueError, match=r"a GIF's fps must be in \[1, 50\]; got 80"):
        video.write_gif(tmp_path / "b.gif", frames, fps=80)
    if video.mp4_missing():
        pytest.skip(f"MP4 needs {video.mp4_missing()} (the render extra)")
    video.write_mp4(tmp_path / "a.mp4", frames, fps=20)
    import imageio.v3 as iio

    decoded = iio.imread(tmp_path / "a.mp4", plugin="pyav")
    assert decoded.shape == (5, 24, 32, 3)  # padded to even sizes
    assert np.abs(decoded[:, 2:-2, 2:14].astype(int) - 200).max() < 12
    assert iio.immeta(tmp_path / "a.mp4", plugin="pyav")["fps"] == 20
    monkeypatch.setattr(video, "mp4_missing", lambda: ["av"])
    with pytest.raises(ValueError, match=r"writing MP4 needs av, not installed: pip install 'mjx_maml\[render\]'"):
        video.write_mp4(tmp_path / "b.mp4", frames, fps=20)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif", "a.mp4"]  # no temporary files left


def test_labelled_frames_put_the_episodes_side_by_side_with_step_reward_and_success():
    frames = np.zeros((3, 2, 60, 200, 3), np.uint8)
    reward, success = np.array([[1.0, 2.0], [3.0, 4.0]]), np.array([[0.0, 0.0], [1.0, 0.0]])
    out = render.labelled_frames(frames, reward, success, ("a", "b"))
    assert out.shape == (3, 60, 2 * 200 + video.GAP, 3)
    assert out[:, :, 200:200 + video.GAP].max() == 0 and out[:, :40, :60].max() > 0 and out[:, :40, 204:264].max() > 0
    assert not np.array_equal(out[1], out[2])  # the step, reward and success lines change
    assert render.outcome(reward[1], success[1]) == "return 7.0, success at step 1"
    assert render.outcome(reward[0], success[0]) == "return 3.0, no success"


# ----------------------------------------------------------------------------------------------- the command
TINY = MAMLConfig(meta_batch_size=2, episodes_per_task=2, horizon=5, hidden_sizes=(4,))
RENDER_ARGS = ["--adapt-steps", "1", "--horizon", "3", "--size", "48", "36", "--fps", "10"]


@pytest.fixture(scope="module")
def reach_run(tmp_path_factory) -> Path:
    """A 1-iteration ML1:reach-v3 run (checkpoint 1)."""
    out = tmp_path_factory.mktemp("reach") / "run"
    train.train(train.TrainConfig(task_set="ML1:reach-v3", iterations=1, checkpoint_every=1, out_dir=out, maml=TINY))
    return out


def test_command_writes_a_video_per_family(gl, reach_run, tmp_path, capsys):
    out = tmp_path / "videos"
    assert exit_code(render.main, ["--run-dir", str(reach_run), "--out", str(out), *RENDER_ARGS]) == 0
    captured = capsys.readouterr()
    for stage in (f"loading the run in {reach_run}", "compiling one call over 1 families: 1 update of 2 episodes x 5 steps",
                  "adapt and play: ran in", "reach-v3: before adaptation: return", "reach-v3: rendered 4 frames of 100x36"):
        assert f"mjx_maml.render: {stage}" in captured.err, captured.err
    expected = [out / f"reach-v3_variant0_adapt1.{fmt}" for fmt in ("mp4", "gif")]
    assert captured.out.startswith(f"done: wrote {expected[0]} (") and f", {expected[1]} (" in captured.out
    from PIL import Image

    gif = Image.open(expected[1])
    assert (gif.n_frames, gif.size, gif.info["duration"]) == (4, (100, 36), 100)
    if not video.mp4_missing():
        import imageio.v3 as iio

        assert iio.imread(expected[0], plugin="pyav").shape == (4, 36, 100, 3)
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in expected)


def plain(text: str) -> str:
    """stderr with tyro's box drawing removed and whitespace collapsed."""
    return " ".join(re.sub(r"[│╭╮╰╯─]", " ", text).split())


@pytest.mark.parametrize("args, message, stop", [
    (["--family", "push-v3"], "--family 'push-v3' is not a meta-test family of task set ML1:reach-v3; allowed: reach-v3",
     "run_episodes"),
    (["--variant", "50"], "--variant 50 is out of range: ML1:reach-v3 has 50 test variants per family (allowed: 0..49)",
     "run_jitted"),
    (["--size", "0", "36"], "width must be an integer number of pixels in [1, 4096]; got 0", "run_jitted"),
    (["--horizon", "501"], "--horizon 501 exceeds the env's episode length 500", "run_jitted"),
])
def test_command_refuses_bad_input_before_compiling(args, message, stop, reach_run, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(render, stop, must_not_run)
    argv = ["--run-dir", str(reach_run), "--out", str(tmp_path / "v"), *RENDER_ARGS, *args]
    assert exit_code(render.main, argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == f"mjx_maml.render: error: {message}", err


@pytest.mark.parametrize("args, message", [
    (["--camera", "side"], "unknown camera 'side'; allowed: topview, corner, corner2, corner3, behindGripper, gripperPOV, default"),
    (["--fps", "80"], "fps must be >= 1, and at most 50 with a GIF (its frame delays are whole centiseconds); got 80"),
    (["--variant=-1"], "variant must be an integer >= 0; got -1"),
])
def test_command_rejects_bad_options_while_parsing(args, message, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(runs, "read_config", must_not_run)
    assert exit_code(render.main, ["--run-dir", str(tmp_path), *args]) == 2
    assert message in plain(capsys.readouterr().err)


def test_a_task_set_without_mjx_envs_is_refused_before_compiling(monkeypatch):
    from types import SimpleNamespace

    from tests import pointmass

    monkeypatch.setattr(render, "run_jitted", must_not_run)
    run = SimpleNamespace(task_set=pointmass.make_task_set(("reach",), 0), task_set_name="test:pointmass", config=TINY)
    with pytest.raises(ValueError, match="task set test:pointmass steps PointMassVectorEnv envs, which envs.render cannot draw"):
        render.run_episodes(render.RenderConfig(run_dir=Path(".")), run, ("reach",))


def test_command_refuses_a_bad_out_dir_or_missing_mp4_packages_at_once(reach_run, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(runs, "load_run", must_not_run)
    afile = tmp_path / "afile"
    afile.write_text("")
    assert exit_code(render.main, ["--run-dir", str(reach_run), "--out", str(afile)]) == 2
    monkeypatch.setattr(render, "mp4_missing", lambda: ["av"])
    assert exit_code(render.main, ["--run-dir", str(reach_run), "--out", str(tmp_path / "v")]) == 2
    assert exit_code(render.main, ["--run-dir", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"mjx_maml.render: error: --out {afile} is a file, not a directory; choose a directory",
        ("mjx_maml.render: error: --formats mp4 needs av, not installed: pip install 'mjx_maml[render]' (or: pip install "
         "imageio av); or pass --formats gif"),
        f"mjx_maml.render: error: run dir {tmp_path / 'nothing'} does not exist",
    ]
