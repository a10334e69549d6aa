"""What a physics step of a union scene costs against its families' own scenes (GitHub issue 17 item 2).

A union scene is one Sawyer scene holding the task bodies of several families (their names prefixed
per family) and every family's contact pairs: the model a design that steps a mixed-family batch in
one physics call would step, each env's family deciding which objects are in play. This script builds
it for the given families and times `mjx.step` on it and on each family's own model: FRAME_SKIP
substeps per env step in one jitted `lax.scan`, `vmap` over B worlds, the mocap target and the gripper
driven by a fixed random walk. Under the jax impl every candidate pair and constraint row costs every
step whether or not its objects are in play, so the union's cost per env is what a union step costs
on the CPU; the sizes that set it (dofs, pairs, constraint rows) are printed beside it.

With `--impl warp` (a GPU with warp-lang) the same is stepped on MuJoCo Warp (envs/warp_physics.py:
contact and constraint buffers sized per scene, FRAME_SKIP substeps then kinematics), which prunes
candidate pairs per world in its broadphase; every family's objects stay where the scene puts them
(none parked away), so the union's figure is an upper bound of a union step's.

    python benchmarks/union_scene_cost.py --families ML10 --batch 32 --steps 10 --repeats 3
    python benchmarks/union_scene_cost.py --families reach-v3,push-v3 --batch 32 --out /tmp/union.json
    python benchmarks/union_scene_cost.py --families ML10 --impl warp --batch 32768 --steps 20 --out union_warp.json

The union takes the elliptic cone if any family uses it (Meta-World's cylinder families do; the
families must share a table); a family's own pairs keep their condim. Only the cost is measured here,
with every family's objects in place: the union step itself (envs/union.py) splits families with
different cones into separate unions and parks the objects not in play.
"""

from __future__ import annotations

import argparse
import json
import time

import common  # noqa: F401  (XLA's CPU flags before JAX starts)
import envs
import envs.task_sets
import jax
import jax.numpy as jnp
import numpy as np
from envs import scene, union
from mujoco import mjx

TASK_SET_FAMILIES = {"ML10": envs.task_sets.ML10_TRAIN, "MT10": envs.task_sets.MT10}


def physics(mj_model, impl: str):
    """(mjx model, initial `mjx.Data`, step(model, data) -> data of one env step, sizes): the scene on the
    jax impl (FRAME_SKIP `mjx.step`s) or on MuJoCo Warp (`WarpPhysics.step`). sizes: dofs, geoms, pairs,
    contact slots and constraint rows per world, which set the step's cost."""
    shape = {"nq": int(mj_model.nq), "nv": int(mj_model.nv), "nbody": int(mj_model.nbody), "ngeom": int(mj_model.ngeom),
             "npair": int(mj_model.npair)}
    if impl == "warp":
        from envs.warp_physics import WarpPhysics

        warp = WarpPhysics("union", mj_model)
        return warp.model, warp.data0, warp.step, {**shape, "ncon": warp.contacts_per_world, "nefc": warp.njmax}
    mx = mjx.put_model(mj_model)
    d0 = mjx.make_data(mx)
    def step(m, d):
        return jax.lax.fori_loop(0, scene.FRAME_SKIP, lambda _, x: mjx.step(m, x), d)

    return mx, d0, step, {**shape, "ncon": int(d0._impl.contact.dist.shape[0]), "nefc": int(d0._impl.efc_J.shape[0])}


def hand_position(mj_model) -> np.ndarray:
    """(3,) the hand's position at qpos0 (MuJoCo's forward kinematics): where the mocap starts."""
    import mujoco

    data = mujoco.MjData(mj_model)
    mujoco.mj_forward(mj_model, data)
    return data.xpos[mj_model.body("hand").id].copy()


def time_steps(mj_model, batch: int, steps: int, repeats: int, impl: str = "jax", compile_only: bool = False) -> dict:
    """Best and mean milliseconds per env step (FRAME_SKIP substeps) of `batch` worlds, the compile time
    in seconds and the model's sizes (with `compile_only`: the compile time and sizes alone)."""
    mx, d0, physics_step, shape = physics(mj_model, impl)
    d0 = d0.replace(mocap_pos=jnp.broadcast_to(jnp.asarray(hand_position(mj_model)), d0.mocap_pos.shape))
    rng = np.random.default_rng(0)
    walk = np.cumsum(rng.uniform(-0.01, 0.01, (steps, batch, 3)), axis=0).astype(np.float32)
    grip = rng.uniform(-1.0, 1.0, (steps, batch, 2)).astype(np.float32)

    def env_step(d, inputs):
        offset, ctrl = inputs
        d = d.replace(mocap_pos=d.mocap_pos.at[0].set(d0.mocap_pos[0] + offset), ctrl=ctrl)
        d = physics_step(mx, d)
        return d, d.qpos[0]

    @jax.jit
    def run(walk, grip):  # (steps, batch, 3), (steps, batch, 2): one world's scan per vmapped world, as the envs
        # roll out (under warp the contact buffer all worlds share then stays unbatched)
        return jax.vmap(lambda w, g: jax.lax.scan(env_step, d0, (w, g))[1], in_axes=1, out_axes=1)(walk, grip)

    walk, grip = jnp.asarray(walk), jnp.asarray(grip)
    t0 = time.perf_counter()
    compiled = run.lower(walk, grip).compile()
    compile_s = time.perf_counter() - t0
    if compile_only:
        return {"compile_s": compile_s, **shape}
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = jax.block_until_ready(compiled(walk, grip))
        runs.append(time.perf_counter() - t0)
    if not np.isfinite(np.asarray(out)).all():
        raise FloatingPointError(f"{mj_model} diverged (non-finite qpos)")
    per_env_step = np.asarray(runs) / (steps * batch)
    return {"compile_s": compile_s, "run_s": runs, "ms_per_env_step_best": 1e3 * float(per_env_step.min()),
            "ms_per_env_step_mean": 1e3 * float(per_env_step.mean()), **shape}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--families", default="ML10", help=f"a task set's families ({', '.join(TASK_SET_FAMILIES)}) "
                        "or a comma-separated list of registered families")
    parser.add_argument("--batch", type=int, default=32, help="worlds stepped side by side (vmap)")
    parser.add_argument("--steps", type=int, default=10, help="env steps (of FRAME_SKIP substeps) per timed run")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--impl", choices=envs.impls.IMPLS, default="jax", help="the physics (module docstring)")
    parser.add_argument("--out", help="JSON file for the results")
    parser.add_argument("--compile-only", action="store_true",
                        help="compile every model's program (JAX's persistent cache, if set, keeps them) and stop")
    args = parser.parse_args()
    families = TASK_SET_FAMILIES.get(args.families) or tuple(f.strip() for f in args.families.split(","))
    unknown = [f for f in families if f not in envs.TASK_NAMES]
    if unknown:
        parser.error(f"unknown families {unknown}; allowed: {', '.join(TASK_SET_FAMILIES)} or registered families")
    for name, value in (("batch", args.batch), ("steps", args.steps), ("repeats", args.repeats)):
        if value < 1:
            parser.error(f"--{name} must be >= 1; got {value}")
    specs = [envs.make(f).scene_spec() for f in families]
    tables = {s.table for s in specs}
    if len(tables) > 1:
        print(f"note: the families' tables differ ({sorted(tables)}); the union takes {specs[0].table!r}")
    cone = "elliptic" if any(s.cone == "elliptic" for s in specs) else "pyramidal"  # the upper bound: one union for all
    models = {"union": scene.build_model(union.union_spec(specs, cone=cone))}  # first: a union that does not compile fails at once
    models.update((f, scene.build_model(s)) for f, s in zip(families, specs))
    rows = {}
    for name, mj_model in [*((f, models[f]) for f in families), ("union", models["union"])]:
        rows[name] = time_steps(mj_model, args.batch, args.steps, args.repeats, args.impl, args.compile_only)
        r = rows[name]
        if args.compile_only:
            print(f"{name:26s} compiled in {r['compile_s']:.1f} s", flush=True)
            continue
        print(f"{name:26s} nv {r['nv']:3d} ngeom {r['ngeom']:3d} pairs {r['npair']:3d} ncon {r['ncon']} nefc {r['nefc']}: "
              f"{r['ms_per_env_step_best']:.3f} ms per env step (best of {args.repeats}; compile {r['compile_s']:.1f} s)",
              flush=True)
    if args.compile_only:
        return
    mean_family = float(np.mean([rows[f]["ms_per_env_step_best"] for f in families]))
    ratio = rows["union"]["ms_per_env_step_best"] / mean_family
    print(f"union / mean family: {ratio:.2f}x per env step ({rows['union']['ms_per_env_step_best']:.3f} vs {mean_family:.3f} ms)")
    if args.out:
        result = {"command": "benchmarks/union_scene_cost.py " + " ".join(f"--{k.replace('_', '-')} {v}" for k, v in vars(args).items() if v is not None),
                  "machine": common.machine_info(), "impl": args.impl, "families": list(families), "batch": args.batch,
                  "steps": args.steps,
                  "rows": rows, "union_over_mean_family": ratio}
        with open(args.out, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
