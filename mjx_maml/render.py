"""`python -m mjx_maml.render`: videos of a trained run's meta-policy before and after adaptation.

For every meta-test family of the run's task set (or the --family ones), on test variant --variant
of its test tasks (goals the run never trained on):

- BEFORE: a deterministic (mean-action) episode of the meta-learned params theta;
- AFTER: one of phi_K, theta after K = --adapt-steps fresh-data updates, each on new stochastic
  episodes of the current params (the run's episodes_per_task x horizon, as `mjx_maml.evaluate`
  adapts by default; `mjx_maml.adaptation.adapt`, the learner's own update).

Both episodes are --horizon steps (default: the env's episode length, 500) and are rendered with
`envs.render` side by side, each frame labelled with its step, that step's reward and success.
Outputs in --out (default `<run-dir>/videos`): `<family>_variant<I>_adapt<K>.mp4` and `.gif` (see
--formats; MP4 needs the `render` extra: `pip install 'mjx_maml[render]'`).

As the other commands: --help imports nothing heavy; the run dir, --out and the MP4 packages are
checked before anything is computed, families, variant, camera and size before anything is compiled
(a bad value: exit code 2 and a message naming it and what is allowed: one line, or, for an option
that fails while parsing, tyro's box as in the other commands); no OpenGL context: exit code 1.
Progress goes to stderr, a final `done: ...` line listing the written files to stdout; files are
written atomically.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import tyro

from mjx_maml import cli, runs
from mjx_maml.evaluate import Log, _quiet, per_task, run_jitted
from mjx_maml.outputs import prepare_output_dir
from mjx_maml.protocol_config import VariantsSettings
from mjx_maml.validation import check_finite_fields
from mjx_maml.video import MAX_GIF_FPS, MP4_INSTALL, annotate, mp4_missing, side_by_side, write_gif, write_mp4

if TYPE_CHECKING:
    import numpy as np

    from mjx_maml.runs import Run

PROG = "mjx_maml.render"
# `envs.render.cameras(env)` of every Meta-World family, listed here so that --help and the config's
# check need no import of the envs (tests/test_render.py checks that the two agree).
CAMERAS: tuple[str, ...] = ("topview", "corner", "corner2", "corner3", "behindGripper", "gripperPOV", "default")
DESCRIPTION = (
    "Videos of a trained run's meta-policy on unseen test goals, before and after K fresh-data adaptation "
    "updates, side by side (one MP4 and one GIF per meta-test family).\n\n"
    f"Cameras (--camera): {', '.join(CAMERAS[:-1])} (Meta-World's) and {CAMERAS[-1]} (MuJoCo's free camera). "
    "Meta-World's corner renders upside down (its pose's up axis points down), so the default here is corner3."
)
Format = Literal["mp4", "gif"]


@dataclasses.dataclass(frozen=True)
class RenderConfig:
    """Before/after-adaptation videos of a run.

    Attributes:
      run_dir: the training run (its config.json and checkpoints/).
      family: meta-test families to render (empty: all of the run's task set's test families).
      adapt_steps: K, fresh-data adaptation updates before the AFTER episode (`mjx_maml.evaluate`'s default).
      variant: which test variant (task vector) of each family, in [0, variants per family).
      horizon: env steps of each rendered episode (0: the env's episode length, 500).
      out: where the videos go (default: <run_dir>/videos).
      camera: `envs.render`'s camera (listed above).
      size: width and height of each panel, pixels.
      fps: frames (env steps) per second of the videos (at most 50 with a GIF).
      formats: which files to write per family.
      seed: seeds the adaptation episodes' action noise.
      checkpoint: the checkpoint (its iteration) to render; 0: the newest.
      compile_cache: JAX's persistent compilation cache directory ("default": $MJX_MAML_JAX_CACHE or
        ~/.cache/mjx_maml/jax; empty: off), as for `mjx_maml.evaluate`.
    """

    run_dir: Path
    family: tuple[str, ...] = ()
    adapt_steps: int = VariantsSettings.adapt_steps
    variant: int = 0
    horizon: int = 0
    out: Path | None = None
    camera: str = "corner3"
    size: tuple[int, int] = (320, 240)
    fps: int = 50
    formats: tuple[Format, ...] = ("mp4", "gif")
    seed: int = 0
    checkpoint: int = 0
    compile_cache: str = "default"

    def __post_init__(self):
        check_finite_fields(self)
        for name in ("adapt_steps", "variant", "horizon", "checkpoint"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be an integer >= 0; got {getattr(self, name)!r}")
        if self.camera not in CAMERAS:
            raise ValueError(f"unknown camera {self.camera!r}; allowed: {', '.join(CAMERAS)}")
        if not self.formats or any(f not in ("mp4", "gif") for f in self.formats):
            raise ValueError(f"formats must be one or both of mp4, gif; got {' '.join(self.formats) or 'none'}")
        if self.fps < 1 or ("gif" in self.formats and self.fps > MAX_GIF_FPS):
            raise ValueError(f"fps must be >= 1, and at most {MAX_GIF_FPS} with a GIF (its frame delays are whole "
                             f"centiseconds); got {self.fps}")

    @property
    def output_dir(self) -> Path:
        """Where the videos go: `out`, or `<run_dir>/videos`."""
        return self.out or Path(self.run_dir) / "videos"


@dataclasses.dataclass(frozen=True)
class Episodes:
    """The episodes of F families to render, BEFORE and AFTER adaptation (host arrays).

    Attributes:
      env: the `envs.VectorEnv` that played them, 2 envs per family (before, after).
      reward: (F, 2, T) reward of each step (Meta-World reward v2, in [0, 10]); [:, 0] before, [:, 1] after.
      success: (F, 2, T) 1.0 where the step succeeded.
      states: env's State at the reset and after each step, leaves (T + 1, F * 2, ...).
    """

    env: Any
    reward: np.ndarray
    success: np.ndarray
    states: Any


def chosen_families(config: RenderConfig, run: Run) -> tuple[str, ...]:
    """--family (duplicates dropped), or every test family; a ValueError names one outside the test families."""
    test = tuple(run.task_set.test_families)
    bad = [f for f in config.family if f not in test]
    if bad:
        raise ValueError(f"--family {bad[0]!r} is not a meta-test family of task set {run.task_set_name}; allowed: {', '.join(test)}")
    return tuple(dict.fromkeys(config.family)) or test


def variant_tasks(run: Run, families: tuple[str, ...], variant: int):
    """(F,) test tasks: variant `variant` of each family's test tasks, family-major."""
    import jax
    import numpy as np

    test = tuple(run.task_set.test_families)
    pool = run.task_set.test_tasks
    per_family = jax.tree.leaves(pool)[0].shape[0] // len(test)
    if not 0 <= variant < per_family:
        raise ValueError(f"--variant {variant} is out of range: {run.task_set_name} has {per_family} test variants per family "
                         f"(allowed: 0..{per_family - 1})")
    rows = np.array([test.index(f) * per_family + variant for f in families])
    return jax.tree.map(lambda x: x[rows], pool)


def run_episodes(config: RenderConfig, run: Run, families: tuple[str, ...], log: Log = _quiet) -> Episodes:
    """Adapts theta on each family's variant and plays the BEFORE and AFTER episodes (one jitted call).

    Raises:
      ValueError: a variant out of range, a horizon over the env's episode length, an env
        `envs.render` cannot draw, or a bad camera or size (all before compiling).
    """
    import jax
    import jax.numpy as jnp

    import envs
    from envs import layout
    from envs.render import check_view
    from mjx_maml.adaptation import adapt
    from mjx_maml.rollout import rollout_with_states

    tasks = variant_tasks(run, families, config.variant)
    episodes, adapt_horizon = run.config.episodes_per_task, run.config.horizon
    env = run.task_set.make_env(families, episodes)
    video_env = run.task_set.make_env(families, 2)
    if not isinstance(video_env, envs.VectorEnv):
        raise ValueError(f"task set {run.task_set_name} steps {type(video_env).__name__} envs, which envs.render cannot draw "
                         "(it draws envs.VectorEnv / MJX family envs)")
    check_view(video_env, config.camera, *config.size)
    horizon = config.horizon or video_env.episode_length
    if horizon > video_env.episode_length:
        raise ValueError(f"--horizon {horizon} exceeds the env's episode length {video_env.episode_length}")
    adapter = run.learner.adapter(run.state)
    n = len(families)

    def run_all(theta, tasks, rng):
        phi = adapt(env, adapter.policy.apply, adapter.update, adapter.advantage_fn, theta,
                    jax.vmap(adapter.init_opt_state)(theta), tasks, rng, config.adapt_steps, adapt_horizon)
        both = jax.tree.map(lambda a, b: jnp.stack([a, b], 1).reshape((2 * n,) + a.shape[1:]), theta, phi)
        traj, states = rollout_with_states(video_env, adapter.policy.apply, both, layout.repeat_episodes(tasks, 2),
                                           jax.random.split(jax.random.PRNGKey(0), 2 * n), horizon, deterministic=True)
        return traj.reward.reshape(n, 2, horizon), traj.success.reshape(n, 2, horizon), states

    log(f"compiling one call over {n} families: {updates(config.adapt_steps)} of {episodes} episodes x {adapt_horizon} steps, "
        f"then the episodes before and after ({horizon} steps)")
    reward, success, states = run_jitted("adapt and play", run_all, (per_task(adapter.params, n), tasks,
                                                                     jax.random.PRNGKey(config.seed)), log)
    return Episodes(video_env, reward, success, states)


def updates(k: int) -> str:
    """'1 update', 'K updates'."""
    return f"{k} update{'s' * (k != 1)}"


def outcome(reward: np.ndarray, success: np.ndarray) -> str:
    """'return R, success at step S' (or 'no success') of one episode's (T,) rewards and successes."""
    import numpy as np

    hit = np.flatnonzero(success > 0)
    return f"return {reward.sum():.1f}, " + (f"success at step {hit[0] + 1}" if hit.size else "no success")


def labelled_frames(frames: np.ndarray, reward: np.ndarray, success: np.ndarray, *titles: tuple[str, str]) -> np.ndarray:
    """The video's frames: both episodes side by side, each frame labelled.

    Args:
      frames: (T + 1, 2, H, W, 3) uint8, frame t of episode j (0: before, 1: after).
      reward, success: (2, T) per step.
      titles: tuples of the two panels' first lines, one tuple per line.

    Returns:
      (T + 1, H, 2 * W + GAP, 3) uint8; frame 0 is the reset, frame t the state after step t.
    """
    import numpy as np

    horizon = reward.shape[1]
    out = []
    for t in range(horizon + 1):
        panels = []
        for j in range(2):
            first = np.flatnonzero(success[j, :t] > 0)
            status = "success: " + ("yes" if t and success[j, t - 1] > 0 else "no")
            status += f" (first at step {first[0] + 1})" if first.size else ""
            step = f"step {t}/{horizon}" + (f"  reward {reward[j, t - 1]:.2f}" if t else "  (reset)")
            panels.append(annotate(frames[t, j], [*(line[j] for line in titles), step, status]))
        out.append(side_by_side(panels))
    return np.stack(out)


def render_videos(config: RenderConfig, log: Log = _quiet) -> list[Path]:
    """Renders the videos of every chosen family and writes them; returns the written files.

    Process-level settings (XLA flags, the compilation cache) are the caller's, as for
    `mjx_maml.evaluate.evaluate`.

    Raises:
      ValueError: a missing run dir or config, a bad --out or missing MP4 packages (before any
        computation); an unknown family, a variant out of range, a bad camera or size (before compiling).
    """
    t_start = time.perf_counter()
    runs.read_config(config.run_dir)
    out_dir = prepare_output_dir(config.output_dir, "--out")
    if "mp4" in config.formats and mp4_missing():
        raise ValueError(f"--formats mp4 needs {' and '.join(mp4_missing())}, not installed: {MP4_INSTALL}; "
                         "or pass --formats gif")
    cli.import_envs()
    import envs

    which = f"checkpoint {config.checkpoint}" if config.checkpoint else "newest checkpoint"
    log(f"loading the run in {config.run_dir} ({which})")
    run = runs.load_run(config.run_dir, config.checkpoint)
    families = chosen_families(config, run)
    episodes = run_episodes(config, run, families, log)
    width, height = config.size
    after = f"after {updates(config.adapt_steps)}"
    written = []
    for f, family in enumerate(families):
        reward, success = episodes.reward[f], episodes.success[f]
        log(f"{family}: before adaptation: {outcome(reward[0], success[0])}; {after}: {outcome(reward[1], success[1])}")
        t0 = time.perf_counter()
        frames = envs.render(episodes.env.envs[f], episodes.states.data[f], config.camera, width, height)
        frames = labelled_frames(frames, reward, success, (f"{family}, variant {config.variant}",) * 2,
                                 ("before adaptation", after))
        log(f"{family}: rendered {frames.shape[0]} frames of {frames.shape[2]}x{frames.shape[1]} "
            f"(camera {config.camera}) in {time.perf_counter() - t0:.1f} s; writing {', '.join(config.formats)}")
        for fmt in config.formats:
            path = out_dir / f"{family}_variant{config.variant}_adapt{config.adapt_steps}.{fmt}"
            (write_mp4 if fmt == "mp4" else write_gif)(path, frames, config.fps)
            written.append(path)
    log(f"done in {time.perf_counter() - t_start:.0f} s")
    return written


def main(argv: list[str] | None = None) -> None:
    """The command line: parses `argv` (default sys.argv), renders, prints a `done: ...` line."""
    try:
        config = tyro.cli(RenderConfig, args=argv, prog="python -m mjx_maml.render", description=DESCRIPTION)
    except ValueError as err:
        cli.exit_with_error(PROG, err, 2)
    cli.configure_process(config.compile_cache)
    from envs.render import NoGLContext

    try:
        written = render_videos(config, lambda message: cli.status(PROG, message))
    except ValueError as err:
        cli.exit_with_error(PROG, err, 2)
    except NoGLContext as err:
        cli.exit_with_error(PROG, err, 1)
    sizes = ", ".join(f"{p} ({p.stat().st_size / 1e6:.2f} MB)" for p in written)
    print(f"done: wrote {sizes}")


if __name__ == "__main__":
    main()
