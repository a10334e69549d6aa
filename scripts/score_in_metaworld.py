#!/usr/bin/env python3
"""Score an exported policy (`python -m mjx_maml.export`) in the REAL Meta-World, on the same goals
its MJX score was measured on, and print the two side by side.

Runs in the reference venv of scripts/record_metaworld_reference.py (Meta-World 3.1.1, MuJoCo 3.3.0,
NumPy; not this package, which needs MuJoCo 4)::

    python3.11 -m venv /path/venv && /path/venv/bin/pip install metaworld==3.1.1 mujoco==3.3.0 jax
    /path/venv/bin/python scripts/score_in_metaworld.py policy.npz [--adapt-steps K] [--json out.json]

Each goal is set with Meta-World's own task encoding (its `_last_rand_vec` from the export, goal
hidden or shown as it was in MJX); the script checks after every reset that Meta-World placed exactly
that task vector, and, for ML1 / MT1 exports, that the goals are those of Meta-World's own benchmark
for the run's seed. The policy is the export's mean action (deterministic, no adaptation), computed in
NumPy float64 with the network and observation standardisation of the export; each episode runs the
export's horizon (500: Meta-World's `max_path_length`) and succeeds if any step's `info["success"]`
is 1, as in MJX.

With `--adapt-steps K` (default: the export's own K) every goal's policy is also adapted IN
Meta-World before a second scored episode: K times, E stochastic episodes of T steps (the export's
`adapt_episodes`, `adapt_horizon`) are played with the current params (Gaussian noise from NumPy,
seeded by `--seed` and the goal; the env gets the action clipped to [-1, 1]) and the export's
`adapt_fn` (the run's own update, serialised with `jax.export`: advantages and the inner step
exactly as in training) turns them into the next params. This needs `jax` in the venv (CPU only;
best the version that exported it, which the export records).

Output: per family, success (%) in MJX and in Meta-World, the goals where they agree, and mean
returns, before and (with K > 0) after adaptation; per goal in `--json`.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import pickle
import sys
import time

import numpy as np

FORMAT = "mjx_maml.policy/2"


def numpy_policy(arrays):
    """obs (39,) -> mean action (4,), float64 (the same computation as mjx_maml.export.numpy_policy)."""
    n_layers = sum(1 for k in arrays if k.startswith("kernel_"))
    var_floor, clip = float(arrays["variance_floor"]), float(arrays["clip"])
    layers = [(arrays[f"kernel_{i}"].astype(np.float64), arrays[f"bias_{i}"].astype(np.float64)) for i in range(n_layers)]
    mean, scale = arrays["obs_mean"].astype(np.float64), 1.0 / np.sqrt(arrays["obs_var"].astype(np.float64) + var_floor)
    standardise = float(arrays["obs_count"]) > 0
    context = arrays["context"].astype(np.float64) if "context" in arrays else np.zeros(0)  # CAVIA's (--context-size)

    def act(obs):
        x = np.asarray(obs, np.float64)
        if standardise:
            x = np.clip((x - mean) * scale, -clip, clip)
        x = np.concatenate([x, np.broadcast_to(context, x.shape[:-1] + context.shape)], axis=-1)
        for i, (kernel, bias) in enumerate(layers):
            x = x @ kernel + bias
            x = np.tanh(x) if i < n_layers - 1 else x
        return x

    return act


def sampling_policy(arrays, rng: np.random.Generator):
    """obs (39,) -> action (4,) float32: a Gaussian sample around the mean action, std exp(log_std)."""
    act, std = numpy_policy(arrays), np.exp(arrays["log_std"].astype(np.float64))

    def sample(obs):
        return (act(obs) + std * rng.standard_normal(std.shape)).astype(np.float32)

    return sample


def load_adaptation(arrays):
    """The export's `adapt_fn` as `(network dict, obs, action, reward, success) -> network dict` (NumPy in / out)."""
    try:
        import jax
    except ImportError as err:
        raise SystemExit("score_in_metaworld: error: --adapt-steps needs jax in this venv (pip install jax)") from err
    meta = json.loads(str(arrays["meta"]))
    if meta.get("jax_version") not in (None, jax.__version__):
        print(f"score_in_metaworld: note: adapt_fn was serialised by jax {meta['jax_version']}, this is jax "
              f"{jax.__version__} (jax.export reads older artifacts within its compatibility window; "
              f"pip install jax=={meta['jax_version']} to match)", file=sys.stderr)
    exported = jax.export.deserialize(bytearray(arrays["adapt_fn"].tobytes()))

    def update(network, obs, action, reward, success):
        out = exported.call(network, *(np.asarray(x, np.float32) for x in (obs, action, reward, success)))
        return {k: np.asarray(v) for k, v in out.items()}

    return update


def network_of(arrays) -> dict:
    """The export's network arrays (the `adapt_fn`'s params): kernel_<i>, bias_<i>, log_std (and context)."""
    return {k: arrays[k] for k in arrays if k.startswith(("kernel_", "bias_")) or k in ("log_std", "context")}


def play(env, reset, act, horizon: int):
    """One episode from `reset()`: (obs (T, 39), action (T, 4), reward (T,), success (T,) of each step's
    `info["success"]`, return, 1-based step of the first success or 0). The env gets
    `clip(act(obs), -1, 1)`; `action` keeps what `act` gave."""
    obs, observations, actions, rewards, successes, first = reset(), [], [], [], [], 0
    for t in range(horizon):
        action = np.asarray(act(obs), np.float32)
        observations.append(np.asarray(obs, np.float32))
        actions.append(action)
        obs, reward, _, truncated, info = env.step(np.clip(action, -1.0, 1.0).astype(np.float32))
        rewards.append(float(reward))
        successes.append(float(info["success"] > 0))
        if first == 0 and info["success"] > 0:
            first = t + 1
        if truncated:
            break
    return (np.stack(observations), np.stack(actions), np.asarray(rewards, np.float32), np.asarray(successes, np.float32),
            float(np.sum(rewards)), first)


def adapt_in_env(env, reset, arrays, update, steps: int, episodes: int, horizon: int, rng: np.random.Generator):
    """The export's arrays with their network after `steps` updates on fresh episodes played in `env`."""
    arrays = dict(arrays)
    for _ in range(steps):
        batch = [play(env, reset, sampling_policy(arrays, rng), horizon)[:4] for _ in range(episodes)]
        obs, action, reward, success = (np.stack(x) for x in zip(*batch))
        if obs.shape[1] != horizon:
            raise SystemExit(f"score_in_metaworld: error: an adaptation episode ended after {obs.shape[1]} of {horizon} steps")
        arrays.update(update(network_of(arrays), obs, action, reward, success))
    return arrays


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


def summary_table(rows, adapt_steps: int) -> list[str]:
    """Markdown lines: per family, success and return in MJX and Meta-World, before and after adaptation."""
    stages = [("", "")] + ([("adapted_", f" after {adapt_steps}")] if adapt_steps else [])
    head = ["family", "goals"]
    for _, label in stages:
        head += [f"success{label} MJX %", f"success{label} Meta-World %", f"goals agreeing{label}",
                 f"return{label} MJX", f"return{label} Meta-World"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for family in dict.fromkeys(r["family"] for r in rows):
        fam = [r for r in rows if r["family"] == family]
        cells = [family, str(len(fam))]
        for stage, _ in stages:
            def mean(key, fam=fam):
                values = [r[key] for r in fam]
                return None if None in values else float(np.mean(values))

            mjx_s, mw_s = mean(f"mjx_{stage}success"), mean(f"metaworld_{stage}success")
            mjx_r, mw_r = mean(f"mjx_{stage}return"), mean(f"metaworld_{stage}return")
            agree = "-" if mjx_s is None else f"{sum(r[f'mjx_{stage}success'] == r[f'metaworld_{stage}success'] for r in fam)}/{len(fam)}"
            cells += ["-" if mjx_s is None else f"{100 * mjx_s:.0f}", f"{100 * mw_s:.0f}", agree,
                      "-" if mjx_r is None else f"{mjx_r:.1f}", f"{mw_r:.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("policy", help="the .npz written by python -m mjx_maml.export")
    parser.add_argument("--adapt-steps", type=int, default=None,
                        help="adaptation updates in Meta-World before the second scored episode (default: the export's; 0: none)")
    parser.add_argument("--seed", type=int, default=0, help="seeds the adaptation episodes' action noise")
    parser.add_argument("--json", help="also write per-goal results to this JSON file")
    args = parser.parse_args(argv)

    try:
        arrays = dict(np.load(args.policy))
        meta = json.loads(str(arrays["meta"]))
    except (OSError, ValueError, KeyError) as err:
        print(f"score_in_metaworld: error: cannot read {args.policy} as an export of python -m mjx_maml.export ({err})", file=sys.stderr)
        return 2
    if meta.get("format") != FORMAT:
        print(f"score_in_metaworld: error: {args.policy} is not a {FORMAT} export (format {meta.get('format')!r})", file=sys.stderr)
        return 2
    adapt_steps = meta.get("adapt_steps", 0) if args.adapt_steps is None else args.adapt_steps
    if adapt_steps < 0:
        print(f"score_in_metaworld: error: --adapt-steps must be >= 0; got {adapt_steps}", file=sys.stderr)
        return 2
    if adapt_steps and "adapt_fn" not in arrays:
        print(f"score_in_metaworld: error: --adapt-steps {adapt_steps}: {args.policy} holds no adapt_fn "
              "(exported before adaptation could be exported; export the run again)", file=sys.stderr)
        return 2
    update = load_adaptation(arrays) if adapt_steps else None
    mjx_adapted = adapt_steps == meta.get("adapt_steps") and "mjx_adapted_success" in arrays  # MJX scored the same K

    import metaworld
    from metaworld.env_dict import ALL_V3_ENVIRONMENTS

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

        def reset(env=env, vec=vec, i=i, family=family):
            """env.reset(), checking that Meta-World placed exactly the exported task vector."""
            obs, _ = env.reset()
            placed = np.asarray(env._last_rand_vec, np.float64)
            if np.abs(placed - np.asarray(vec[: len(placed)], np.float64)).max() > 1e-6:
                raise SystemExit(f"score_in_metaworld: error: goal {i} ({family}): Meta-World placed {placed}, not {vec}")
            if reference is not None and np.abs(reference[:, : len(placed)] - placed).max(-1).min() > 1e-6:
                raise SystemExit(f"score_in_metaworld: error: goal {i} ({family}) is not among Meta-World's "
                                 f"{meta['task_set']} {meta['split']} goals for seed {meta['seed']}")
            return obs

        *_, ret, first = play(env, reset, act, horizon)
        row = {"goal": i, "family": family, "rand_vec": np.asarray(vec[:size], np.float64).tolist(),
               "mjx_success": float(arrays["mjx_success"][i]), "metaworld_success": float(first > 0),
               "mjx_return": float(arrays["mjx_return"][i]), "metaworld_return": ret,
               "mjx_first_success": int(arrays["mjx_first_success"][i]), "metaworld_first_success": first}
        if adapt_steps:
            adapted = adapt_in_env(env, reset, arrays, update, adapt_steps, int(meta["adapt_episodes"]),
                                   int(meta["adapt_horizon"]), np.random.default_rng([args.seed, i]))
            *_, ret, first = play(env, reset, numpy_policy(adapted), horizon)
            row.update({"metaworld_adapted_success": float(first > 0), "metaworld_adapted_return": ret,
                        "metaworld_adapted_first_success": first})
            for key in ("success", "return", "first_success"):
                row[f"mjx_adapted_{key}"] = float(arrays[f"mjx_adapted_{key}"][i]) if mjx_adapted else None
        rows.append(row)
    elapsed = time.perf_counter() - t0

    adaptation = (f"; adapted {adapt_steps} x {meta['adapt_episodes']} episodes x {meta['adapt_horizon']} steps, "
                  f"noise seed {args.seed}" + ("" if mjx_adapted else " (MJX not adapted with this K)")) if adapt_steps else ""
    print(f"{args.policy}: {meta['algorithm']} run {meta['run_dir']} (iteration {meta['iteration']}, "
          f"{meta['task_set']} seed {meta['seed']}, {meta['split']} goals), mean action, {horizon} steps{adaptation}; "
          f"Meta-World {importlib.metadata.version('metaworld')}, MuJoCo {importlib.metadata.version('mujoco')}, {elapsed:.0f} s")
    print("\n".join(summary_table(rows, adapt_steps)))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"meta": meta, "adapt_steps": adapt_steps, "seed": args.seed, "goals": rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
