"""Config validation and --resume failure modes of `mjx_maml.train.train`."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
from pathlib import Path

import jax
import jax.numpy as jnp
import pytest

import envs.task_sets
from tests import pointmass  # noqa: F401  (registers the task set "test:pointmass")
from mjx_maml.checkpoint import Checkpointer
from mjx_maml.normalization import ObsStats
from mjx_maml.agents.maml import MAMLConfig, TrainState
from mjx_maml.train import TrainConfig, train

TINY = MAMLConfig(meta_batch_size=2, episodes_per_task=2, horizon=5, hidden_sizes=(4,))


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("meta_batch_size", 0, "meta_batch_size must be a positive integer; got 0"),
        ("episodes_per_task", -1, "episodes_per_task must be a positive integer; got -1"),
        ("horizon", 0, "horizon must be a positive integer"),
        ("adapt_steps", 0, "adapt_steps must be a positive integer"),
        ("ppo_epochs", 0, "ppo_epochs must be a positive integer"),
        ("outer_epochs", 0, "outer_epochs must be a positive integer"),
        ("hidden_sizes", (), "hidden_sizes must be a non-empty tuple"),
        ("hidden_sizes", (8, 0), "hidden_sizes must be a non-empty tuple"),
        ("inner_lr", 0.0, "inner_lr must be > 0; got 0.0"),
        ("outer_lr", -0.1, "outer_lr must be > 0; got -0.1"),
        ("clip", 0.0, "clip must be > 0"),
        ("success_bonus", -1.0, "success_bonus must be >= 0; got -1.0"),
        ("inner_max_kl", -0.1, "inner_max_kl must be >= 0; got -0.1"),
        ("gamma", 1.5, r"gamma must be in \[0, 1\]"),
        ("gae_lambda", -0.5, r"gae_lambda must be in \[0, 1\]"),
        ("baseline", "critic", "unknown baseline 'critic'; allowed: linear, linear_std, time, value"),
        ("estimator", "maml++", "unknown estimator 'maml\\+\\+'; allowed: lvc, naive, dice"),
    ],
)
def test_maml_config_rejects(field, value, message):
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(TINY, **{field: value})


def test_the_inner_kl_cap_is_for_the_sgd_step():
    with pytest.raises(ValueError, match=r"inner_max_kl 0\.5 caps the 'sgd' inner step; inner_step 'kl' sizes each step "
                                         r"to inner_kl_target \(0\.01\) itself"):
        dataclasses.replace(TINY, inner_step="kl", inner_max_kl=0.5)


@pytest.mark.parametrize("field", ["iterations", "checkpoint_every"])
def test_train_config_rejects_non_positive(field):
    with pytest.raises(ValueError, match=f"{field} must be a positive integer; got 0"):
        TrainConfig(**{field: 0})


def test_unknown_task_set():
    with pytest.raises(ValueError, match="'ML7:nope'"):
        envs.task_sets.get("ML7:nope", 0)


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A 2-iteration point-mass run with checkpoints at 1 and 2."""
    out = tmp_path_factory.mktemp("run") / "out"
    config = TrainConfig(task_set="test:pointmass", iterations=2, checkpoint_every=1, out_dir=out, maml=TINY)
    train(config)
    return config


def copy_run(config: TrainConfig, tmp_path: Path, **changes) -> TrainConfig:
    shutil.copytree(config.out_dir, tmp_path / "out")
    return dataclasses.replace(config, out_dir=tmp_path / "out", **changes)


def test_refuses_to_overwrite_a_run(finished_run):
    with pytest.raises(ValueError, match="already holds a run"):
        train(finished_run)


def test_resume_needs_a_run(tmp_path):
    config = TrainConfig(task_set="test:pointmass", out_dir=tmp_path / "empty", resume=True, maml=TINY)
    with pytest.raises(ValueError, match="no run in"):
        train(config)


def test_resume_without_checkpoint(finished_run, tmp_path):
    config = copy_run(finished_run, tmp_path, resume=True)
    shutil.rmtree(config.out_dir / "checkpoints")
    with pytest.raises(ValueError, match="no checkpoint in"):
        train(config)


def test_resume_with_corrupt_checkpoint(finished_run, tmp_path):
    """Every checkpoint corrupt (a corrupt newest one alone falls back: tests/test_faults.py); one more
    iteration asked for, since a resume with nothing left to do reads no checkpoint."""
    config = copy_run(finished_run, tmp_path, resume=True, iterations=3)
    for path in (config.out_dir / "checkpoints").rglob("*"):
        if path.is_file():
            path.write_bytes(b"garbage")
    with pytest.raises(ValueError, match="corrupt or incompatible"):
        train(config)


def test_resume_with_a_different_config(finished_run, tmp_path):
    config = copy_run(finished_run, tmp_path, resume=True, seed=1)
    with pytest.raises(ValueError, match="seed: saved 0, now 1"):
        train(config)


def test_config_json_records_the_impl_used_and_a_resume_keeps_it(finished_run, tmp_path):
    saved = json.loads((finished_run.out_dir / "config.json").read_text())
    assert finished_run.impl == "auto" and saved["impl"] == "jax"  # the point-mass set steps its own (JAX) envs
    assert finished_run.mixed_step == "auto" and saved["mixed_step"] == "per-family"  # resolved as the impl
    with pytest.raises(ValueError, match="impl must be one of 'jax', 'warp', 'auto'; got 'wrap'"):
        TrainConfig(impl="wrap")
    config = copy_run(finished_run, tmp_path, resume=True, impl="warp")
    with pytest.raises(ValueError, match="impl: saved 'jax', now 'warp'"):
        train(config)
    config = dataclasses.replace(config, impl="auto", mixed_step="union")  # "auto" would keep the saved one
    with pytest.raises(ValueError, match="mixed_step: saved 'per-family', now 'union'"):
        train(config)


def test_unfinished_save_is_ignored_and_resume_extends_the_run(finished_run, tmp_path):
    """A step orbax did not finalise (killed mid-save: `<step>.orbax-checkpoint-tmp*`) is skipped."""
    config = copy_run(finished_run, tmp_path, resume=True, iterations=3)
    partial = config.out_dir / "checkpoints" / "3.orbax-checkpoint-tmp-1234"
    partial.mkdir()
    (partial / "junk").write_text("half written")
    assert Checkpointer(config.out_dir / "checkpoints").latest_step() == 2
    lines = (config.out_dir / "metrics.jsonl").read_text().splitlines()
    assert [json.loads(line)["iteration"] for line in lines] == [1, 2]
    train(config)
    lines = (config.out_dir / "metrics.jsonl").read_text().splitlines()
    assert [json.loads(line)["iteration"] for line in lines] == [1, 2, 3]


def test_checkpoint_is_written_to_a_temporary_dir_then_renamed(tmp_path, monkeypatch):
    renames = []
    rename = os.rename
    monkeypatch.setattr(os, "rename", lambda src, dst: (renames.append((str(src), str(dst))), rename(src, dst))[1])
    checkpointer = Checkpointer(tmp_path / "ck")
    state = TrainState(params={"w": jnp.ones(3)}, inner_lrs={"w": jnp.ones(3)}, opt_state=(), obs_stats=ObsStats.init(3),
                       rng=jax.random.PRNGKey(0), iteration=jnp.array(4, jnp.int32))
    checkpointer.save(state)
    final = str((tmp_path / "ck" / "4").absolute())
    assert (final + ".orbax-checkpoint-tmp", final) in [(src.split("-tmp")[0] + "-tmp", dst) for src, dst in renames]
    assert checkpointer.latest_step() == 4


def test_presets_pick_the_algorithm_settings_and_later_options_override_them():
    from mjx_maml.agents.maml_config import PAPER_SETTINGS
    from mjx_maml.train import preset_config, split_preset

    assert split_preset(["--iterations", "3"]) == ("default", ["--iterations", "3"])
    assert split_preset(["--preset", "paper", "--inner-lr", "0.05"]) == ("paper", ["--inner-lr", "0.05"])
    assert split_preset(["--preset=paper"]) == ("paper", [])
    paper = preset_config("paper").maml
    assert all(getattr(paper, k) == v for k, v in PAPER_SETTINGS.items())
    assert (paper.meta_batch_size, paper.episodes_per_task, paper.horizon) == (10, 4, 150)  # the run's size stays
    default = preset_config("default").maml
    large = preset_config("large").maml
    assert (large.meta_batch_size, large.episodes_per_task) == (20, 20)
    assert dataclasses.replace(large, meta_batch_size=default.meta_batch_size, episodes_per_task=default.episodes_per_task) == default
    assert default == TrainConfig().maml and default.outer_step == "trpo" and default.inner_lr == 0.1
    with pytest.raises(ValueError, match="unknown preset 'fast'; allowed: default"):
        split_preset(["--preset", "fast"])
    # through the command line's parser: options beside the preset override single settings of it
    from mjx_maml.train import parse_args

    for argv in (["--preset", "paper", "--inner-lr", "0.05"], ["--inner-lr", "0.05", "--preset=paper"]):
        config = parse_args(argv).maml
        assert (config.inner_lr, config.ppo_epochs, config.outer_step) == (0.05, 3, "ppo")
    assert parse_args(["--ppo-epochs", "2"]).maml == dataclasses.replace(TrainConfig().maml, ppo_epochs=2)
    with pytest.raises(ValueError, match="--preset needs a name"):
        split_preset(["--preset"])


def test_a_resume_takes_every_option_it_is_not_given_from_the_saved_run(tmp_path):
    """`--out-dir DIR --resume` continues the run as it was started (its config.json): the task set,
    sizes, preset settings and iterations are the saved run's, options given override single ones,
    and the per-call settings (time budget, devices) are this call's alone. A resume that names a
    --preset is taken as given."""
    from mjx_maml.train import check_resumable, config_json, parse_args, preset_config

    started = parse_args(["--task-set", "PAPER", "--preset", "paper", "--meta-batch-size", "4", "--horizon", "30",
                          "--iterations", "50", "--time-budget", "300", "--cpu-devices", "2", "--impl", "jax",
                          "--out-dir", str(tmp_path)])
    (tmp_path / "config.json").write_text(json.dumps(config_json(started)))
    resumed = parse_args(["--out-dir", str(tmp_path), "--resume"])
    assert resumed == dataclasses.replace(started, resume=True, time_budget=0.0, cpu_devices=0)
    check_resumable(json.loads((tmp_path / "config.json").read_text()), resumed)  # nothing differs
    more = parse_args(["--resume", "--iterations", "80", "--time-budget", "60", f"--out-dir={tmp_path}"])
    assert (more.iterations, more.time_budget, more.maml) == (80, 60.0, started.maml)
    # an option given beside --resume still overrides, and check_resumable names it if it changes numbers
    changed = parse_args(["--out-dir", str(tmp_path), "--resume", "--inner-lr", "0.5"])
    assert changed.maml == dataclasses.replace(started.maml, inner_lr=0.5)
    with pytest.raises(ValueError, match=r"maml\.inner_lr: saved 0\.01, now 0\.5$"):
        check_resumable(json.loads((tmp_path / "config.json").read_text()), changed)
    # a resume that names a preset is taken as given: the old rule, every numbers-changing option repeated
    named = parse_args(["--out-dir", str(tmp_path), "--resume", "--preset", "paper"])
    assert named == dataclasses.replace(preset_config("paper"), out_dir=tmp_path, resume=True)
    with pytest.raises(ValueError, match=r"task_set: saved 'PAPER', now 'ML1:reach-v3'"):
        check_resumable(json.loads((tmp_path / "config.json").read_text()), named)
    # no saved run: the command line as given (check_run_dir then names the missing config.json)
    assert parse_args(["--out-dir", str(tmp_path / "none"), "--resume"]).task_set == TrainConfig().task_set
    (tmp_path / "config.json").write_text("{not json")
    with pytest.raises(ValueError, match=r"--resume: .*config\.json does not hold the saved options of a run"):
        parse_args(["--out-dir", str(tmp_path), "--resume"])


def test_a_run_saved_before_a_setting_existed_resumes_and_evaluates_as_it_was_trained(tmp_path):
    """A config.json without `maml.inner_clip` (saved when the inner surrogate was clipped at `clip`)
    resumes with inner_clip = its clip, which check_resumable accepts, and evaluation reads it so."""
    from mjx_maml import runs
    from mjx_maml.train import check_resumable, config_json, parse_args

    started = parse_args(["--task-set", "ML1:reach-v3", "--clip", "0.2", "--out-dir", str(tmp_path)])
    saved = config_json(started)
    del saved["maml"]["inner_clip"]
    (tmp_path / "config.json").write_text(json.dumps(saved))
    resumed = parse_args(["--out-dir", str(tmp_path), "--resume"])
    assert (resumed.maml.inner_clip, resumed.maml.clip) == (0.2, 0.2)
    check_resumable(runs.upgraded(saved), resumed)
    assert runs.read_config(tmp_path)["maml"]["inner_clip"] == 0.2
    assert runs.upgraded({"maml": {"clip": 0.2}})["maml"] == {"clip": 0.2, "inner_clip": 0.2, "inner_max_kl": 0.0}
    with pytest.raises(ValueError, match=r"maml\.inner_clip: saved 0\.2, now 0\.0$"):
        check_resumable(runs.upgraded(saved), parse_args(["--out-dir", str(tmp_path), "--resume", "--inner-clip", "0"]))


def test_the_ablations_all_arm_is_the_default_config():
    """benchmarks/maml_ablation.py's "all" arm (every change on top of --preset paper, at the default
    run size) trains exactly what `python -m mjx_maml.train` trains."""
    from mjx_maml.train import parse_args
    from tests.scripts import load_script

    ablation = load_script("benchmarks/maml_ablation.py")
    assert parse_args(["--preset", "paper", *ablation.SIZE, *ablation.ARMS["all"]]).maml == TrainConfig().maml
    assert parse_args(["--preset", "paper", *ablation.SIZE]).maml != TrainConfig().maml


def test_a_meta_batch_that_does_not_split_over_the_devices_is_named():
    from mjx_maml.agents.maml_config import MAMLConfig

    assert MAMLConfig(meta_batch_size=4, episodes_per_task=3).envs_per_family(2) == 6
    with pytest.raises(ValueError, match=r"meta_batch_size 3 does not divide over 2 devices; use a multiple of 2"):
        MAMLConfig(meta_batch_size=3).envs_per_family(2)


def test_the_lapack_guard_counts_the_envs_of_every_family(monkeypatch, tmp_path):
    """`envs.runtime.lapack_may_deadlock` is asked with every family's envs per device: PAPER's ten
    families at 2 tasks x 3 episodes step 60 envs, which hung on two host devices while the trainer
    counted one family's (6) and kept jaxlib's LAPACK (twenty-first session)."""
    import envs.runtime

    class Asked(Exception):
        pass

    def asked(host_devices, envs_per_device):
        raise Asked(host_devices, envs_per_device)

    monkeypatch.setattr(envs.runtime, "lapack_may_deadlock", asked)
    maml = dataclasses.replace(TINY, meta_batch_size=len(jax.devices()) * 2, episodes_per_task=3)
    with pytest.raises(Asked) as err:
        train(TrainConfig(task_set="PAPER", out_dir=tmp_path / "out", maml=maml))
    assert err.value.args == (len(jax.devices()), 10 * 2 * 3)
