#!/usr/bin/env python3
"""Score an exported policy (`python -m mjx_maml.export`) in the REAL Meta-World, on the same goals
its MJX score was measured on, and print the two side by side.

Runs in the reference venv of scripts/record_metaworld_reference.py (Meta-World 3.1.1, MuJoCo 3.3.0,
NumPy; not this package, which needs MuJoCo 4)::

    python3.11 -m venv /path/venv && /path/venv/bin/pip install metaworld==3.1.1 mujoco==3.3.0
    /path/venv/bin/python scripts/score_in_metaworld.py policy.npz [--json out.json]

Each goal is set with Meta-World's own task encoding (its `_last_rand_vec` from the export, goal
hidden or shown as it was in MJX); the script checks after every reset that Meta-World placed exactly
that task vector, and, for ML1 / MT1 exports, that the goals are those of Meta-World's own benchmark
for the run's seed. The policy is the export's mean action (deterministic, no adaptation), computed in
NumPy float64 with the network and observation standardisation of the export; each episode runs the
export's horizon (500: Meta-World's `max_path_length`) and succeeds if any step's `info["success"]`
is 1, as in MJX.

Output: per family, success (%) in MJX and in Meta-World, the goals where they agree, and mean
returns; per goal in `--json`.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import pickle
import sys
import time

import numpy as np

FORMAT = "mjx_maml.policy/1"


def numpy_policy(arrays):
    """obs (39,) -> mean action (4,), float64 (the same computation as mjx_maml.export.numpy_policy)."""
    n_layers = sum(1 for k in arrays if k.startswith("kernel_"))
    var_floor, clip = float(arrays["variance_floor"]), float(arrays["clip"])
    layers = [(arrays[f"kernel_{i}"].astype(np.float64), arrays[f"bias_{i}"].astype(np.float64)) for i in range(n_layers)]
    mean, scale = arrays["obs_mean"].astype(np.float64), 1.0 / np.sqrt(arrays["obs_var"].astype(np.float64) + var_floor)
    standardise = float(arrays["obs_count"]) > 0

    def act(obs):
        x = np.asarray(obs, np.float64)
        if standardise:
            x = np.clip((x - mean) * scale, -clip, clip)
        for i, (kernel, bias) in enumerate(layers):
            x = x @ kernel + bias
            x = np.tanh(x) if i < n_layers - 1 else x
        return x

    return act


def benchmark_rand_vecs(metaworld, task_set: str, seed: int, split: str):
    """Meta-World's own task vectors of an ML1 / MT1 task set for `seed` (None for other sets)."""
    kind, _, family = task_set.partition(":")
    if kind == "ML1":
        bench = metaworld.ML1(family, seed=seed)
        tasks = bench.test_tasks if split == "test" else bench.train_tasks
    elif kind == "MT1":
        tasks = metaworld.MT1(family, seed=seed).train_tasks
    else:
        return None
    return np.array([pickle.loads(t.data)["rand_vec"] for t in tasks])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("policy", help="the .npz written by python -m mjx_maml.export")
    parser.add_argument("--json", help="also write per-goal results to this JSON file")
    args = parser.parse_args(argv)

    import metaworld
    from metaworld.env_dict import ALL_V3_ENVIRONMENTS

    arrays = dict(np.load(args.policy))
    meta = json.loads(str(arrays["meta"]))
    if meta.get("format") != FORMAT:
        print(f"score_in_metaworld: error: {args.policy} is not a {FORMAT} export (format {meta.get('format')!r})", file=sys.stderr)
        return 2
    act = numpy_policy(arrays)
    families, rand_vecs, observable = arrays["goal_family"], arrays["goal_rand_vec"], arrays["goal_observable"]
    reference = benchmark_rand_vecs(metaworld, meta["task_set"], meta["seed"], meta["split"])
    horizon = int(meta["horizon"])
    envs, rows, t0 = {}, [], time.perf_counter()
    for i, (family, vec, shown) in enumerate(zip(families.tolist(), rand_vecs, observable)):
        cls = ALL_V3_ENVIRONMENTS[family]
        env = envs.setdefault(family, cls())
        size = len(env._random_reset_space.low)  # the family's task-vector length (the export pads to 6)
        data = {"env_cls": cls, "rand_vec": np.asarray(vec[:size], np.float64), "partially_observable": not bool(shown)}
        env.set_task(metaworld.Task(env_name=family, data=pickle.dumps(data)))
        obs, _ = env.reset()
        placed = np.asarray(env._last_rand_vec, np.float64)
        if np.abs(placed - np.asarray(vec[: len(placed)], np.float64)).max() > 1e-6:
            print(f"score_in_metaworld: error: goal {i} ({family}): Meta-World placed {placed}, not {vec}", file=sys.stderr)
            return 1
        if reference is not None and np.abs(reference[:, : len(placed)] - placed).max(-1).min() > 1e-6:
            print(f"score_in_metaworld: error: goal {i} ({family}) is not among Meta-World's {meta['task_set']} "
                  f"{meta['split']} goals for seed {meta['seed']}", file=sys.stderr)
            return 1
        ret, first = 0.0, 0
        for t in range(horizon):
            obs, reward, _, truncated, info = env.step(np.clip(act(obs), -1.0, 1.0).astype(np.float32))
            ret += float(reward)
            if first == 0 and info["success"] > 0:
                first = t + 1
            if truncated:
                break
        rows.append({"goal": i, "family": family, "rand_vec": placed.tolist(),
                     "mjx_success": float(arrays["mjx_success"][i]), "metaworld_success": float(first > 0),
                     "mjx_return": float(arrays["mjx_return"][i]), "metaworld_return": ret,
                     "mjx_first_success": int(arrays["mjx_first_success"][i]), "metaworld_first_success": first})
    elapsed = time.perf_counter() - t0

    print(f"{args.policy}: {meta['algorithm']} run {meta['run_dir']} (iteration {meta['iteration']}, "
          f"{meta['task_set']} seed {meta['seed']}, {meta['split']} goals), mean action, {horizon} steps; "
          f"Meta-World {importlib.metadata.version('metaworld')}, MuJoCo {importlib.metadata.version('mujoco')}, {elapsed:.0f} s")
    print("| family | goals | success MJX % | success Meta-World % | goals agreeing | return MJX | return Meta-World |")
    print("|---|---|---|---|---|---|---|")
    for family in dict.fromkeys(r["family"] for r in rows):
        fam = [r for r in rows if r["family"] == family]

        def mean(key, fam=fam):
            return float(np.mean([r[key] for r in fam]))

        agree = sum(r["mjx_success"] == r["metaworld_success"] for r in fam)
        print(f"| {family} | {len(fam)} | {100 * mean('mjx_success'):.0f} | {100 * mean('metaworld_success'):.0f} | "
              f"{agree}/{len(fam)} | {mean('mjx_return'):.1f} | {mean('metaworld_return'):.1f} |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"meta": meta, "goals": rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
