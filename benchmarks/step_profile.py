"""Where one env step's time goes: MJX's physics pipeline timed piece by piece for a batch of envs.

For one task family at batch size `--batch`, each piece of one physics substep (`mjx.step`) is
vmapped, jitted (in a loop of `--loops` calls, amortising dispatch) and timed on realistic data (the state after `--warm-steps` random
steps), feeding each piece the previous piece's output:

  kinematics   smooth.kinematics, com_pos, camlight, tendon, crb, tendon_armature, factor_m
  collision    collision_driver.collision (the task's contact pairs)
  constraint   constraint.make_constraint + transmission (Jacobians of contacts and the mocap weld)
  dynamics     fwd_velocity, fwd_actuation, fwd_acceleration (bias forces, actuators, qacc_smooth)
  solve        solver.solve (Newton, `envs.scene.SOLVER_ITERATIONS` iterations + linesearch)
  integrate    euler (implicit joint damping: one more factorisation)

An env step is 5 substeps plus Meta-World's observation and reward (with one more kinematics
pass); that last part is reported as the env step minus 5 x `mjx.step`.

Example:
  python benchmarks/step_profile.py --task push-v3 --batch 1024
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import common
import jax
import numpy as np
from mujoco import mjx
from mujoco.mjx._src import collision_driver, constraint, forward, smooth, solver

from envs.scene import FRAME_SKIP

PIECES = {
    "kinematics": lambda m, d: smooth.factor_m(m, smooth.tendon_armature(m, smooth.crb(m, smooth.tendon(m, smooth.camlight(m, smooth.com_pos(m, smooth.kinematics(m, d))))))),
    "collision": collision_driver.collision,
    "constraint": lambda m, d: smooth.transmission(m, constraint.make_constraint(m, d)),
    "dynamics": lambda m, d: forward.fwd_acceleration(m, forward.fwd_actuation(m, forward.fwd_velocity(m, d))),
    "solve": solver.solve,
    "integrate": forward.euler,
}


def time_fn(fn, data_arg: int, *args, loops: int, repeats: int) -> tuple[float, object]:
    """(median seconds per call, output) of `fn(*args)`, called `loops` times inside one jit.

    Each call perturbs qpos of argument `data_arg` (an mjx.Data or an env State) by i * 1e-12 so
    XLA cannot hoist the work out of the loop; the dispatch of one jitted call is paid once per
    `loops` calls.
    """

    def perturbed(i):
        x = args[data_arg]
        data = x.data if hasattr(x, "obs") else x
        data = data.replace(qpos=data.qpos + i * 1e-12)
        x = x.replace(data=data) if hasattr(x, "obs") else data
        return args[:data_arg] + (x,) + args[data_arg + 1:]

    looped = jax.jit(lambda: jax.lax.fori_loop(0, loops, lambda i, _: fn(*perturbed(i)), fn(*args)))
    compiled = looped.lower().compile()
    out = jax.block_until_ready(compiled())
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        out = jax.block_until_ready(compiled())
        times.append(time.perf_counter() - t)
    return float(np.median(times)) / (loops + 1), out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 1)[1])
    parser.add_argument("--task", default="push-v3")
    parser.add_argument("--batch", type=int, default=1024)
    parser.add_argument("--warm-steps", type=int, default=10, help="random env steps before profiling")
    parser.add_argument("--loops", type=int, default=10, help="calls per jitted timing loop")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs of each loop")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args(argv)

    program = common.SteppingProgram((args.task,), args.batch, args.warm_steps)
    env = program.env.envs[0]
    state = program.reset_fn()(program.tasks())
    state, _ = program.run_fn()(state, program.actions())
    fam_state = jax.tree.map(lambda x: x[0], state.data[0])  # the family's batched State
    actions = program.actions()[0, 0]
    body_pos = fam_state.info["body_pos"]
    load_before = common.load_average()

    timing = {"loops": args.loops, "repeats": args.repeats}
    env_step_s, _ = time_fn(jax.vmap(env.step), 0, fam_state, actions, **timing)
    substep = jax.vmap(lambda bp, d: mjx.step(env._model(bp), d))
    substep_s, _ = time_fn(substep, 1, body_pos, fam_state.data, **timing)
    pieces, data = {}, fam_state.data
    for name, piece in PIECES.items():
        vpiece = jax.vmap(lambda bp, d, piece=piece: piece(env._model(bp), d))
        pieces[name], data = time_fn(vpiece, 1, body_pos, data, **timing)

    per_step = {name: FRAME_SKIP * s for name, s in pieces.items()}
    per_step["obs_reward_kinematics"] = env_step_s - FRAME_SKIP * substep_s
    result = {
        "machine": common.machine_info(),
        "command": " ".join(sys.argv),
        "task": args.task,
        "batch": args.batch,
        "env_step_s": env_step_s,
        "substep_s": substep_s,
        "substep_pieces_s": pieces,
        "per_env_step_s": per_step,
        "load_before": load_before,
        "load_after": common.load_average(),
    }
    print(f"{args.task} batch {args.batch}: env step {env_step_s * 1e3:.2f} ms ({args.batch / env_step_s:.0f} env-steps/s), "
          f"mjx.step {substep_s * 1e3:.2f} ms, pieces sum {sum(pieces.values()) * 1e3:.2f} ms | load {load_before}")
    print(f"{'piece':<24} {'ms / env step':>14} {'share':>7}")
    for name, s in per_step.items():
        print(f"{name:<24} {s * 1e3:14.2f} {s / env_step_s:7.1%}")
    if args.out:
        args.out.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
