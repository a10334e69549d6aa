"""Brax's own PPO on our task families: which ones single-task PPO learns here, after how many env steps.

A learning check with a trusted peer trainer (GitHub issue 18 item 4), and a strong "PPO from scratch"
row for Table II. For each family, `brax.training.agents.ppo.train` trains
`mjx_maml.brax_adapter.BraxAdapter(family, goal_observable=True, impl=...)` (a fresh task variant every
episode, the goal in the observation) with MuJoCo Playground's manipulation PPO settings (its
PandaPickCube config, `mujoco_playground/config/manipulation_params.py`): 2 048 envs, batch 512 x 32
minibatches x unroll 10 (163 840 env steps per training step), 8 updates per batch, discount 0.97,
learning rate 1e-3, entropy cost 0.02, policy 4 x 32, value 5 x 256, observation normalisation
(`--discounting`, `--learning-rate` and `--entropy-cost` override three of them).
Episodes are Meta-World's 500 steps and the reward is scaled by `--reward-scaling` (0.1: Meta-World's
per-step reward is in [0, 10], Playground's manipulation rewards are O(1)).

At each of `--evals` points (brax's `num_evals`: before training, then after every
`num_timesteps / (evals - 1)` env steps, rounded up to whole training steps) the deterministic policy
(the mean action) runs one 500-step episode on each of `--eval-variants` task variants, the same
variants at every point (drawn with `--eval-seed`, independent of training); success is Meta-World's:
the episode succeeded at some step. Written to `--out` (JSON): per family, every point's env steps,
success rate, mean return and wall-clock since the start; the config; the machine.

Across capped calls (e.g. the 10-minute GPU-machine calls): with `--checkpoint-dir DIR` the policy,
value and normaliser parameters are saved at every eval point before the point is recorded (Brax's
PPO checkpoint, `brax.training.agents.ppo.checkpoint`, in DIR/<family>/<env steps>; the newest only,
~1.1 MB a family at Playground's network sizes), and a later call with the same options and
`--resume` continues each family from its last recorded point until `--num-timesteps`, with the same
spacing of eval points; it first scores the restored policy again (the JSON's `restored`). Brax's
`ppo.train` restores parameters only: the resumed call starts a fresh Adam state, fresh episodes and
a new seed (`--seed` + the env steps done), so a resumed run is not bit-for-bit an uninterrupted one.
Without `--resume`, an `--out` that already holds eval points is refused (nothing recorded is
overwritten).

  python benchmarks/brax_ppo.py --tasks reach-v3 --num-timesteps 2000000 --evals 3 --out /tmp/ppo.json
  # issue 18's rows, one family per process (one GPU: run them side by side, gpu_session.sh JOBS=4),
  # the same command with --resume in the next call if the first one's time ran out:
  python benchmarks/brax_ppo.py --tasks push-v3 --num-timesteps 50000000 --evals 11 --impl warp \
      --out OUT/ppo_push.json --checkpoint-dir OUT/ckpt [--resume]
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import shutil
import sys
import time
from pathlib import Path

import common
import jax
import jax.numpy as jnp
from brax.training.agents.ppo import checkpoint as ppo_checkpoint
from brax.training.agents.ppo import networks as ppo_networks
from brax.training.agents.ppo import train as ppo

import envs
from mjx_maml.brax_adapter import BraxAdapter

EPISODE_LENGTH = 500  # Meta-World's max_path_length
# MuJoCo Playground's PandaPickCube PPO config (manipulation_params.brax_ppo_config), all but the episode
# length, the step budget, the number of evals and the reward scale, which are this script's options.
PLAYGROUND_PPO = {
    "num_envs": 2048, "batch_size": 512, "num_minibatches": 32, "unroll_length": 10, "num_updates_per_batch": 8,
    "discounting": 0.97, "learning_rate": 1e-3, "entropy_cost": 2e-2, "normalize_observations": True, "action_repeat": 1,
}
SIZES = ("num_envs", "batch_size", "num_minibatches", "unroll_length")  # options (defaults: PLAYGROUND_PPO)
# Float options (defaults: PLAYGROUND_PPO): the test each value must pass, and its wording in the error.
RATES = {"discounting": (lambda v: 0 < v <= 1, "in (0, 1]"), "learning_rate": (lambda v: 0 < v < math.inf, "> 0 and finite"),
         "entropy_cost": (lambda v: 0 <= v < math.inf, ">= 0 and finite")}
PLAYGROUND_NETWORKS = {"policy_hidden_layer_sizes": (32, 32, 32, 32), "value_hidden_layer_sizes": (256,) * 5}


def _check(args: argparse.Namespace) -> None:
    """Every option checked before anything is built or compiled; errors name the value and what is allowed."""
    for name in args.tasks:
        envs.registry.check_name(name)
    envs.impls.check(args.impl)
    for option, low in (("num_timesteps", 1), ("evals", 2), ("eval_variants", 1), *((key, 1) for key in SIZES)):
        if getattr(args, option) < low:
            raise SystemExit(f"--{option.replace('_', '-')} must be >= {low}; got {getattr(args, option)}")
    if args.reward_scaling <= 0:
        raise SystemExit(f"--reward-scaling must be > 0; got {args.reward_scaling}")
    for key, (allowed, wording) in RATES.items():
        if not allowed(getattr(args, key)):
            raise SystemExit(f"--{key.replace('_', '-')} must be {wording}; got {getattr(args, key)}")
    if (args.batch_size * args.num_minibatches) % args.num_envs:  # brax's ppo.train asserts it, after building
        raise SystemExit(f"--num-envs must divide --batch-size x --num-minibatches ({args.batch_size} x "
                         f"{args.num_minibatches}); got {args.num_envs}")
    if args.resume and not (args.out and args.checkpoint_dir):
        raise SystemExit("--resume continues the run of --out from --checkpoint-dir: give both "
                         f"(got --out {args.out}, --checkpoint-dir {args.checkpoint_dir})")


def run_settings(args: argparse.Namespace) -> dict:
    """What a resumed run must share with the run it continues (recorded in the JSON)."""
    return {"impl": envs.impls.resolve(args.impl), "episode_length": EPISODE_LENGTH,
            "ppo": {**ppo_settings(args), "reward_scaling": args.reward_scaling, **PLAYGROUND_NETWORKS},
            "num_timesteps": args.num_timesteps, "evals": args.evals, "eval_variants": args.eval_variants,
            "eval_seed": args.eval_seed, "seed": args.seed}


def previous_run(args: argparse.Namespace) -> dict | None:
    """The results of `--out` to continue (`--resume`), or None for a new run; errors name what is wrong
    (an `--out` with points but no `--resume`, settings that differ, a missing checkpoint), before anything
    is built."""
    if not (args.out and args.out.exists()):
        if args.resume:
            raise SystemExit(f"--resume: --out {args.out} does not exist; start the run without --resume")
        return None
    previous = json.loads(args.out.read_text())
    recorded = {fam["family"]: fam.get("points", []) for fam in previous.get("families", [])}
    if not args.resume:
        if any(recorded.values()):
            raise SystemExit(f"--out {args.out} already holds eval points ({', '.join(recorded)}): pass --resume "
                             "(with --checkpoint-dir) to continue that run, or choose another --out")
        return None
    wanted = json.loads(json.dumps(run_settings(args)))  # tuples as JSON lists, like the recorded ones
    differ = [key for key in wanted if previous.get(key) != wanted[key]]
    if differ:
        what = "; ".join(f"{key}: {previous.get(key)!r} there, {wanted[key]!r} here" for key in differ)
        raise SystemExit(f"--resume: {args.out} was made with other settings ({what}); resume with the options "
                         f"of its command: {previous.get('command')}")
    for name, points in recorded.items():
        if name in args.tasks and points and points[-1]["env_steps"] < args.num_timesteps:
            ckpt = checkpoint_path(args, name, points[-1]["env_steps"])
            if not ckpt.exists():
                raise SystemExit(f"--resume: {name} stopped at {points[-1]['env_steps']} env steps but its "
                                 f"checkpoint {ckpt} does not exist (was --checkpoint-dir {args.checkpoint_dir} carried along?)")
    return previous


def checkpoint_path(args: argparse.Namespace, name: str, env_steps: int) -> Path:
    """Where `brax.training.agents.ppo.checkpoint.save` puts `name`'s parameters at `env_steps`."""
    return args.checkpoint_dir / name / f"{env_steps:012d}"


# Below this many env steps per env per training step, a batch holds one short slice of one phase of
# the episode: Meta-World never terminates, so the envs reset together and stay in lockstep. Measured
# on push-v3 (benchmarks/RESULTS.md §10, eighteenth session): 80 (512 envs at 8 minibatches, 2 048 at the
# default 32) learn within 1.2 M env steps; 20 (8 192 envs at 32) does not learn in 50 M.
MIN_STEPS_PER_ENV = 80


def lockstep_warning(args: argparse.Namespace) -> str | None:
    """A warning when each env advances fewer than `MIN_STEPS_PER_ENV` steps per training step; None otherwise."""
    steps = args.batch_size * args.num_minibatches * args.unroll_length  # env steps per training step
    per_env = steps // args.num_envs
    if per_env >= MIN_STEPS_PER_ENV:
        return None
    fix = (f"use at most {steps // MIN_STEPS_PER_ENV} envs" if steps >= MIN_STEPS_PER_ENV else
           f"no number of envs gives {MIN_STEPS_PER_ENV} at this batch: raise --batch-size x --num-minibatches x --unroll-length")
    return (f"--num-envs {args.num_envs}: each env advances {per_env} steps per training step (batch {args.batch_size} x "
            f"{args.num_minibatches} minibatches x unroll {args.unroll_length}), 1/{EPISODE_LENGTH // max(per_env, 1)} of a "
            f"{EPISODE_LENGTH}-step episode, and the envs stay in lockstep (Meta-World never terminates): every batch is one "
            f"slice of the same phase of the episode. Measured, PPO then does not learn push-v3 (benchmarks/RESULTS.md §10); {fix}")


def ppo_settings(args: argparse.Namespace) -> dict:
    """`ppo.train`'s keyword arguments of PLAYGROUND_PPO, with the options' sizes and rates."""
    return {**PLAYGROUND_PPO, **{key: getattr(args, key) for key in (*SIZES, *RATES)}}


def success_evaluator(name: str, impl: str, n_variants: int, seed: int):
    """`evaluate(make_policy, params) -> (success rate, mean return)` of the deterministic policy.

    One `EPISODE_LENGTH`-step episode on each of `n_variants` fixed goal-observable variants of `name`
    (`envs.sample_tasks` with `seed`), stepped in one jitted `lax.scan` over a `vmap` of the envs.
    Success: `info["success"]` at some step; return: the sum of the unscaled rewards.
    """
    env = envs.make(name, impl=impl)
    tasks = envs.sample_tasks(jax.random.PRNGKey(seed), name, n_variants, goal_observable=True)
    reset_keys = jax.random.split(jax.random.PRNGKey(seed + 1), n_variants)
    compiled = {}

    def evaluate(make_policy, params) -> tuple[float, float]:
        if "rollout" not in compiled:  # brax hands the same make_policy at every point: compile once

            @jax.jit
            def rollout(params):
                policy = make_policy(params, deterministic=True)
                state = jax.vmap(env.reset)(reset_keys, tasks)

                def step(state, _):
                    action, _ = policy(state.obs, jax.random.PRNGKey(0))
                    state = jax.vmap(env.step)(state, action)
                    return state, (state.info["success"], state.reward)

                _, (success, reward) = jax.lax.scan(step, state, None, length=EPISODE_LENGTH)
                return jnp.mean(jnp.max(success, axis=0) > 0), jnp.mean(jnp.sum(reward, axis=0))

            compiled["rollout"] = rollout
        rate, ret = compiled["rollout"](params)
        return float(rate), float(ret)

    return evaluate


def train_family(name: str, args: argparse.Namespace, record: dict, save) -> None:
    """Brax PPO on one family; its eval points (env steps, success, return, wall-clock of the training
    calls so far) go into `record["points"]`, and `save()` runs after each (a run cut off by its time
    limit keeps them; with `--checkpoint-dir` each point's parameters are saved first). A `record`
    with points (`--resume`) continues from its last one."""
    points = record.setdefault("points", [])
    done = points[-1]["env_steps"] if points else 0
    if done >= args.num_timesteps:
        print(f"{name}: done already ({done:,d} env steps)", flush=True)
        return
    evaluate = success_evaluator(name, args.impl, args.eval_variants, args.eval_seed)
    restore = checkpoint_path(args, name, done) if points else None
    wall_before = points[-1]["wall_s"] if points else 0.0
    start = time.perf_counter()
    network_factory = functools.partial(ppo_networks.make_ppo_networks, **PLAYGROUND_NETWORKS)
    environment = BraxAdapter(name, goal_observable=True, impl=args.impl)
    ckpt_config = ppo_checkpoint.network_config(  # what Brax's checkpoint records of the networks
        environment.observation_size, environment.action_size, PLAYGROUND_PPO["normalize_observations"],
        network_factory) if args.checkpoint_dir else None

    def at_eval_point(current_step, make_policy, params):
        env_steps = done + int(current_step)
        rate, ret = evaluate(make_policy, params)
        wall = round(wall_before + time.perf_counter() - start, 1)
        if restore and current_step == 0:  # the restored policy, scored again: it should match its point
            record.setdefault("restored", []).append({"env_steps": done, "success": rate, "return": ret})
            print(f"{name}: resumed at {done:,d} env steps from {restore}: success {rate:6.1%}  return {ret:8.1f} "
                  f"(recorded: {points[-1]['success']:.1%}, {points[-1]['return']:.1f})", flush=True)
            return
        if ckpt_config is not None:
            newest = checkpoint_path(args, name, env_steps)
            ppo_checkpoint.save(newest.parent, env_steps, params, ckpt_config)
            for older in newest.parent.iterdir():  # a resume needs the newest only
                if older != newest:
                    shutil.rmtree(older)
        points.append({"env_steps": env_steps, "success": rate, "return": ret, "wall_s": wall})
        print(f"{name}: {env_steps:>11,d} env steps  success {rate:6.1%}  return {ret:8.1f}  ({wall:.0f} s)", flush=True)
        save()

    ppo.train(
        environment=environment, num_timesteps=args.num_timesteps - done, episode_length=EPISODE_LENGTH,
        num_evals=args.evals - len(points) + 1 if points else args.evals, reward_scaling=args.reward_scaling,
        seed=args.seed + done, network_factory=network_factory, run_evals=False, policy_params_fn=at_eval_point,
        restore_checkpoint_path=restore, **ppo_settings(args),
    )
    record["train_s"] = round(wall_before + time.perf_counter() - start, 1)
    save()


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line, unchecked (`_check` and `previous_run` check it)."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", nargs="+", default=["push-v3", "sweep-into-v3", "handle-pull-v3", "drawer-close-v3"])
    p.add_argument("--num-timesteps", type=int, default=50_000_000, help="env steps per family")
    p.add_argument("--evals", type=int, default=6, help="eval points, the first before training (brax's num_evals)")
    p.add_argument("--eval-variants", type=int, default=50, help="fixed task variants each eval point runs")
    p.add_argument("--eval-seed", type=int, default=1000)
    for key in SIZES:
        p.add_argument(f"--{key.replace('_', '-')}", type=int, default=PLAYGROUND_PPO[key])
    for key in RATES:
        p.add_argument(f"--{key.replace('_', '-')}", type=float, default=PLAYGROUND_PPO[key])
    p.add_argument("--reward-scaling", type=float, default=0.1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--impl", default="auto", help="physics: jax, warp or auto (warp on a GPU with warp-lang)")
    p.add_argument("--out", type=Path, help="JSON results file")
    # absolute: orbax (under Brax's checkpointing) refuses a relative checkpoint path when it saves
    p.add_argument("--checkpoint-dir", type=lambda text: Path(text).absolute(), help="save the parameters at every eval point here (DIR/<family>/<env steps>, the newest kept)")
    p.add_argument("--resume", action="store_true", help="continue the run of --out from --checkpoint-dir (module docstring)")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    _check(args)
    previous = previous_run(args)
    warning = lockstep_warning(args)
    if warning:
        print(f"brax_ppo.py: warning: {warning}", file=sys.stderr, flush=True)
    envs.runtime.install_brax_compat()
    results = {"machine": common.machine_info(), "command": " ".join(sys.argv), **run_settings(args),
               "warning": warning, "families": []}
    if previous:  # the first call's command and machine stay; each call's are listed
        calls = previous.get("calls", [{"machine": previous["machine"], "command": previous["command"]}])
        results = {**previous, "calls": [*calls, {"machine": results["machine"], "command": results["command"]}]}

    def save() -> None:
        if args.out:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(json.dumps(results, indent=1))

    for name in args.tasks:
        record = next((fam for fam in results["families"] if fam["family"] == name), None)
        if record is None:
            record = {"family": name}
            results["families"].append(record)
        train_family(name, args, record, save)
    for fam in results["families"]:
        print(fam["family"], " ".join(f"{p['env_steps'] / 1e6:.1f}M:{p['success']:.0%}" for p in fam["points"]))


if __name__ == "__main__":
    main()
