"""Wall-clock of one MAML-PPO meta-iteration (`mjx_maml.agents.maml.MAMLLearner`), split into pieces.

Sizes:
  ml10     ML10's per-iteration sample count: 20 tasks x 10 episodes x 500 steps, before and again
           after adaptation, over `--families`: ML10's 10 meta-train families (default) or PAPER's,
           2 tasks each, or the first N families of `envs.TASK_NAMES` x (20 / N) tasks each.
  default  the trainer's default (`mjx_maml.train.TrainConfig().maml` on its default task set).

Pieces, the learner's stages, each separately jitted and timed on the outputs of the previous ones:
  pre_rollout   `rollout` with theta (reset + horizon steps of every env and the policy)
  pre_adv       per-task baseline fit + GAE of the pre-adaptation data
  adapt         the inner PPO steps: theta -> phi_i
  post_rollout  `rollout` with phi_i (the same compiled function as pre_rollout)
  post_adv      baseline + GAE of the post-adaptation data
  outer         the outer step (`--outer-step`): TRPO (meta-gradient, CG over Hessian-vector products
                through the inner steps, line search) or `outer_epochs` x (meta-gradient + Adam)
and the total: the trainer's single jitted `meta_iteration` (what `mjx_maml.train` runs).

Examples:
  python benchmarks/meta_iteration.py --size default
  python benchmarks/meta_iteration.py --size ml10 --families PAPER --out /tmp/ml10.json
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from pathlib import Path

import common
import jax
import jax.numpy as jnp
import numpy as np

import envs
from envs import layout, registry, task_sets
from mjx_maml.agents.maml import MAMLConfig, MAMLLearner
from mjx_maml.train import TrainConfig

ML10_TASKS = 20
ML10_EPISODES = 10
ML10_HORIZON = 500


def mixed_task_set(families: tuple[str, ...], seed: int = 0) -> task_sets.TaskSet:
    """A TaskSet over `families` with Meta-World's seeded task vectors (goal hidden, as ML10)."""
    vecs = task_sets.meta_world_rand_vecs(families, seed)
    tasks = layout.concat_families([registry.make_tasks(name, v, goal_observable=False) for name, v in vecs.items()])
    return task_sets.TaskSet(f"mixed:{len(families)}", families, families, tasks, tasks)


FAMILY_SETS = {"ML10": task_sets.ML10_TRAIN, "PAPER": task_sets.PAPER_TRAIN}


def ml10_size_families(spec: str) -> tuple[str, ...]:
    """The families of `--families`: "ML10" / "PAPER" (their meta-train families) or a count N
    (the first N of `envs.TASK_NAMES`); N must divide ML10's 20 tasks."""
    if spec in FAMILY_SETS:
        families = FAMILY_SETS[spec]
    elif spec.isdigit() and 1 <= int(spec) <= len(envs.TASK_NAMES):
        families = envs.TASK_NAMES[: int(spec)]
    else:
        raise ValueError(f"--families must be one of {', '.join(FAMILY_SETS)} or a count in [1, {len(envs.TASK_NAMES)}]; got {spec!r}")
    if ML10_TASKS % len(families):
        raise ValueError(f"--families: {len(families)} families do not divide ML10's {ML10_TASKS} tasks")
    return tuple(registry.check_name(f) for f in families)


def setup(size: str, families_spec: str, impl: str = "jax", mixed_step: str = "per-family"):
    """(config, env, task_set, description) of a benchmark size, its envs on physics `impl` (envs/impls.py)
    stepping several families as `mixed_step` says (`envs.task_sets.with_impl`)."""
    if size == "ml10":
        families = ml10_size_families(families_spec)
        n_families = len(families)
        config = MAMLConfig(meta_batch_size=ML10_TASKS // n_families, episodes_per_task=ML10_EPISODES, horizon=ML10_HORIZON)
        task_set = task_sets.with_impl(mixed_task_set(families), impl, mixed_step)
    else:
        train = TrainConfig()
        config = train.maml
        task_set = task_sets.get(train.task_set, train.seed, impl=impl, mixed_step=mixed_step)
        families = task_set.train_families
    env = task_set.make_env(families, config.envs_per_family(1))  # the pieces and the total run on one device
    desc = (
        f"{size}: {len(families)} families x {config.meta_batch_size} tasks x {config.episodes_per_task} episodes "
        f"x {config.horizon} steps ({', '.join(families)}), impl {task_sets.impl_of(task_set)}, "
        f"mixed step {task_sets.mixed_step_of(task_set)}"
    )
    return config, env, task_set, desc


def pieces(learner: MAMLLearner, obs_stats):
    """The meta-iteration's stages (`MAMLLearner`'s methods) as separately jitted functions, with the
    policy standardised by `obs_stats` as the trainer's iteration does."""
    policy = learner.acting_policy(obs_stats)
    return (
        jax.jit(learner.sample),
        jax.jit(lambda params, tasks, rngs: learner.rollout(params, tasks, rngs, policy)),
        jax.jit(learner.advantages),
        # one inner step: its data gets the step axis K = 1 that `adapt` and `outer_step` take
        jax.jit(lambda theta, pre, pre_adv: learner.adapt(theta, *with_step_axis((pre, pre_adv)), None, obs_stats)),
        jax.jit(lambda params, opt_state, pre, pre_adv, post, post_adv: learner.outer_step(
            params, None, opt_state, *with_step_axis((pre, pre_adv)), post, post_adv, obs_stats)),
    )


def with_step_axis(tree):
    """One inner step's data as the (K = 1, ...) stack of inner steps."""
    return jax.tree.map(lambda x: x[None], tree)


def timed(fn, *args, repeats: int, compile_only: bool = False) -> tuple[float, float, object]:
    """(compile s, median run s, output) of jitted fn on args; one untimed warm-up run.

    With `compile_only`: (compile s, nan, the output's shapes and shardings) without running fn;
    args may be such `jax.ShapeDtypeStruct`s, which lower to the same program as the arrays would.
    """
    t0 = time.perf_counter()
    lowered = fn.lower(*args)
    compiled = lowered.compile()
    compile_s = time.perf_counter() - t0
    if compile_only:
        out = jax.tree.map(lambda s, sharding: jax.ShapeDtypeStruct(s.shape, s.dtype, sharding=sharding), lowered.out_info, compiled.output_shardings)
        return compile_s, float("nan"), out
    out = jax.block_until_ready(compiled(*args))
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        out = jax.block_until_ready(compiled(*args))
        times.append(time.perf_counter() - t)
    return compile_s, float(np.median(times)), out


def nan_to_none(tree):
    """The result with NaN floats (the run times of --compile-only) as None, so the JSON is standard."""
    return jax.tree.map(lambda x: None if isinstance(x, float) and x != x else x, tree)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 1)[1])
    parser.add_argument("--size", choices=("ml10", "default"), default="ml10")
    parser.add_argument("--families", default="ML10", help="ml10 size: ML10 or PAPER (their 10 meta-train families, 2 tasks each) or a count N of envs.TASK_NAMES (divides 20)")
    parser.add_argument("--repeats", type=int, default=2, help="timed runs per piece after one warm-up run")
    parser.add_argument("--skip-pieces", action="store_true", help="time only the single jitted meta_iteration")
    parser.add_argument("--skip-total", action="store_true", help="time only the separately jitted pieces")
    parser.add_argument("--compile-only", action="store_true", help="compile every program and stop (fills JAX's persistent compilation cache when JAX_COMPILATION_CACHE_DIR is set; see gpu_session.sh)")
    parser.add_argument("--impl", choices=envs.impls.CHOICES, default="auto", help="the envs' physics: jax (MJX), warp (MuJoCo Warp) or auto (warp on a GPU with warp-lang, else jax); recorded as \"impl\"")
    parser.add_argument("--mixed-step", choices=task_sets.MIXED_STEPS, default="per-family", help="several families stepped one physics call per family (per-family), per union scene (union: envs/union.py) or per union on the elliptic cone (union-elliptic); recorded as \"mixed_step\"")
    parser.add_argument("--out", type=Path, help="write the results as JSON here")
    args = parser.parse_args(argv)

    try:
        config, env, task_set, desc = setup(args.size, args.families, args.impl, args.mixed_step)
    except ValueError as err:
        parser.error(str(err))
    learner = MAMLLearner(config, env, task_set)
    train_state = learner.init(jax.random.PRNGKey(0))
    print(desc, f"| {learner.env_steps_per_iteration} env steps per iteration | load {common.load_average()}", flush=True)
    result = {
        "machine": common.machine_info(),
        "command": " ".join(sys.argv),
        "size": args.size,
        "impl": task_sets.impl_of(task_set),
        "mixed_step": task_sets.mixed_step_of(task_set),
        "description": desc,
        "env_steps_per_iteration": learner.env_steps_per_iteration,
        "compile_only": args.compile_only,
        "pieces": {},
    }
    measure = functools.partial(timed, repeats=args.repeats, compile_only=args.compile_only)

    if not args.skip_pieces:
        if config.adapt_steps != 1:
            parser.error(f"the pieces time one inner step; this size has adapt_steps={config.adapt_steps} (use --skip-pieces)")
        sample, do_rollout, task_adv, adapt, outer = pieces(learner, train_state.obs_stats)
        tasks, keys = sample(jax.random.PRNGKey(1))  # keys (N, adapt_steps + 1, 2): one per rollout
        theta = train_state.params
        theta_per_task = jax.tree.map(lambda x: jnp.broadcast_to(x, (learner.n_tasks,) + x.shape), theta)
        stages = {}
        stages["pre_rollout"] = measure(do_rollout, theta_per_task, tasks, keys[:, 0])
        pre = stages["pre_rollout"][2]
        stages["pre_adv"] = measure(task_adv, pre)
        pre_adv = stages["pre_adv"][2]
        stages["adapt"] = measure(adapt, theta, pre, pre_adv)
        phi = stages["adapt"][2]
        stages["post_rollout"] = measure(do_rollout, phi, tasks, keys[:, 1])
        post = stages["post_rollout"][2]
        stages["post_adv"] = measure(task_adv, post)
        stages["outer"] = measure(outer, theta, train_state.opt_state, pre, pre_adv, post, stages["post_adv"][2])
        for name, (compile_s, run_s, _) in stages.items():
            result["pieces"][name] = {"compile_s": compile_s, "run_s": run_s}
            print(f"  {name:<13} {run_s:9.3f} s   (compile {compile_s:6.1f} s)", flush=True)
        result["pieces_sum_s"] = sum(p["run_s"] for p in result["pieces"].values())
        print(f"  {'sum':<13} {result['pieces_sum_s']:9.3f} s   | load {common.load_average()}", flush=True)

    if not args.skip_total:
        compile_s, run_s, _ = measure(learner.meta_iteration, train_state, jax.random.PRNGKey(2))
        result["total"] = {"compile_s": compile_s, "run_s": run_s, "env_steps_per_s": learner.env_steps_per_iteration / run_s}
        print(f"  {'meta_iteration':<13} {run_s:9.3f} s   (compile {compile_s:6.1f} s) "
              f"= {result['total']['env_steps_per_s']:.0f} env-steps/s | load {common.load_average()}", flush=True)
    result["peak_memory_bytes"] = common.peak_memory_bytes()
    result["load_average_end"] = common.load_average()
    if args.out:
        args.out.write_text(json.dumps(nan_to_none(result), indent=1))


if __name__ == "__main__":
    main()
