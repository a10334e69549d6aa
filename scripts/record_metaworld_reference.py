#!/usr/bin/env python3
"""Record reference trajectories and benchmark data from the REAL Meta-World (v3).

The main project (JAX/MJX re-implementation) cannot import Meta-World itself; its
tests read the small ``.npz``/``.json`` files this script writes instead.

Reference environment (separate from the project venv)::

    python3.11 -m venv /path/venv
    /path/venv/bin/pip install metaworld==3.1.1 mujoco==3.3.0 packaging

Run (from the repository root; writes to ``tests/data/metaworld`` by default)::

    /path/venv/bin/python scripts/record_metaworld_reference.py
    /path/venv/bin/python scripts/record_metaworld_reference.py --tasks push-v3 reach-v3
    /path/venv/bin/python scripts/record_metaworld_reference.py --only trajectories

The output is deterministic for a given ``--seed`` (and given library versions).

Files written to ``--out``:

``<task>.npz`` (one per task), episode ``e`` uses ``MT1(task, seed).train_tasks[e]``
(goal observable).  Actions are the task's scripted policy
(``metaworld.policies.ENV_POLICY_MAP``), passed to ``env.step`` *unclipped* as
float32 (exactly what the policy returns; the env clips internally), except that
on every step with probability ``--p-random`` (0.3) the action is replaced by a
uniform random action in [-1, 1]^4 (float32).  Each episode has its own
``np.random.default_rng([seed, crc32(task), e])`` that draws one uniform and one
random action every step.  If no episode reaches success inside the stored window,
episode 0 is re-run with the pure scripted policy (``p_random[0] == 0``).
Every episode is simulated until its first success (or 500 steps) so that
``first_success_step`` is known, but only the first ``--steps`` steps are stored.

  per step (E, T, ...): ``obs`` (clipped obs returned by step), ``action``,
  ``reward``, ``success``, ``info_<key>`` for the other info entries,
  ``tcp`` (env.tcp_center), ``left_pad``/``right_pad`` (body xpos),
  ``qpos``, ``qvel``, ``mocap_pos``, ``target_pos_step`` (env._target_pos), all read
  right after ``step`` returned.
  per episode (E, ...), read right after ``reset``: ``rand_vec``, ``reset_obs``,
  ``obj_init_pos``, ``target_pos`` (= env._target_pos), ``init_tcp``,
  ``init_left_pad``, ``init_right_pad``, ``hand_init_pos``, ``reset_qpos``,
  ``reset_qvel``, ``reset_mocap_pos``, ``reset_tcp``, ``reset_left_pad``,
  ``reset_right_pad``, plus every numeric attribute of ``self`` the task source
  refers to (discovered from the class source, stored under its attribute name,
  e.g. ``peg_head_pos_init``, ``_lever_pos_init``, ``maxPushDist``,
  ``TARGET_RADIUS``; ``init_config`` entries as ``init_config/<key>``); NaN where
  an attribute is missing/None in an episode.  ``self_attr_names`` lists them.
  ``first_success_step`` (E,) 1-based step count at which info["success"] first
  was 1 (-1: never within 500 steps); ``p_random`` (E,); ``task_index`` (E,).
  metadata: ``partially_observable`` (False), ``meta`` (JSON string: versions,
  seed, task, joint/qpos layout, live-view attributes, ...).

``tasksets.npz``: task vectors of Meta-World's own benchmarks, keys like
``ML1/push-v3/seed42/train`` -> (50, k), ``MT1/push-v3/seed0/train``,
``ML10/seed42/train/<env>``, ``ML10/seed42/test/<env>``, ``MT10/seed42/train/<env>`` (the same for
ML25, ML45, MT25 and MT50: ``ML_BENCHMARKS``, ``MT_BENCHMARKS``), plus ``.../env_names`` (task order of
the flat task lists), ``ML10/train_env_names``, ``ML10/train_class_names`` (and test),
``MT10/train_env_names``, and ``meta``.

``scripted_success.json``: scripted-policy success rate over the first 20 tasks of
``MT1(task, seed=0).train_tasks`` (goal observable, 500 steps max, success at any
step; the episode stops at the first success) and the first-success step (1-based).

``drawer-close-v3_push_on.npz``: one drawer-close-v3 episode whose policy keeps pushing after closing
(docs/metaworld.md §2.6; benchmarks/RESULTS.md §12): the drawer at x = ``PUSH_ON_X`` (0.098), goal
observable; ``SawyerDrawerCloseV3Policy`` until the first success, then the constant action
``PUSH_ON_ACTION`` (forward and down, gripper idle) to step 500. Per step (500, ...): ``action`` (float32
as passed), ``hand`` (obs[0:3]), ``obs``, ``drawer_q`` (qpos of ``goal_slidey``), ``reward``, ``success``;
``rand_vec`` (3,), ``first_success_step``, ``meta``.

``handle-pull-v3_housing_push.npz`` (``--only housing_push``; benchmarks/RESULTS.md §15): one handle-pull-v3
episode (``MT1(task, seed).train_tasks[0]``, goal observable) whose hand goes to ``HOUSING_PUSH_WAYPOINT``
(16 cm to the +x side of the housing, z 0.12, fingers closed) and then pushes at full speed in -x into the
housing's side wall for 60 steps. Per step (160, ...): ``action`` (float32 as passed), ``hand`` (obs[0:3]);
``rand_vec`` (3,), ``meta``.

``noisy_expert.json`` (``--only noisy_expert``; issue 19 item 5): the scripted expert with pre-drawn
Gaussian action noise, per set of ``NOISY_SETS`` (push-v3 and shelf-place-v3 on the first 20 MT1(seed=0)
train tasks; push-v3's issue-19 task with 20 noise draws; handle-pull-v3 on the first 20 train tasks with
noise of std 1, which exercises the handle's contacts as an exploring policy does): action =
float32(policy(obs) + noise[t]), noise = ``np.random.default_rng([0, crc32(task), e]).normal(0, sigma,
(500, 4))`` for episode e (so the same noise can be fed to ours; sigma 0.1 unless the set names its own),
goal observable, success at any step of 500; per set its sigma, success rate, first-success steps, task
vectors and each episode's sum |noise| (to check the noise is the same).

With ``--merge`` the four shared files (``tasksets.npz``, ``scripted_success.json``, ``settle.json``,
``noisy_expert.json``)
keep the entries of the tasks not given and replace those of the tasks given (``tasksets.npz``'s entries of the
benchmarks are recorded again each time); without it they are rewritten for exactly ``--tasks``.

``settle.json``: the robot state right after ``reset()`` (arm joints right_j0..6 and
finger slides r_close/l_close by joint name, their qvel, hand xpos, tcp, mocap) for
the first 5 MT1(seed=0) tasks, with the max deviation across those tasks.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import inspect
import json
import os
import pickle
import platform
import re
import sys
import time
import warnings
import zlib

import numpy as np

warnings.filterwarnings("ignore")  # policies warn when their P-gain saturates

import metaworld  # noqa: E402
import mujoco  # noqa: E402
from metaworld.policies import ENV_POLICY_MAP  # noqa: E402
from metaworld.sawyer_xyz_env import SawyerXYZEnv  # noqa: E402

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# ML10 train + test, MT10 and the extra single tasks of docs/metaworld.md §2.
ALL_TASKS = [
    "reach-v3",
    "push-v3",
    "pick-place-v3",
    "door-open-v3",
    "drawer-open-v3",
    "drawer-close-v3",
    "button-press-topdown-v3",
    "peg-insert-side-v3",
    "window-open-v3",
    "window-close-v3",
    "sweep-v3",
    "sweep-into-v3",
    "handle-pull-v3",
    "handle-press-v3",
    "lever-pull-v3",
    "push-back-v3",
    "button-press-v3",
    "coffee-push-v3",
    "plate-slide-v3",
    "basketball-v3",
    "door-close-v3",
    "shelf-place-v3",
    "button-press-wall-v3",
    "button-press-topdown-wall-v3",
    "reach-wall-v3",
    "push-wall-v3",
    "handle-press-side-v3",
    "handle-pull-side-v3",
    "door-lock-v3",
    "door-unlock-v3",
    "plate-slide-side-v3",
    "plate-slide-back-v3",
    "plate-slide-back-side-v3",
    "coffee-button-v3",
    "coffee-pull-v3",
    "dial-turn-v3",
    "faucet-open-v3",
    "faucet-close-v3",
    "hand-insert-v3",
    "pick-out-of-hole-v3",
    "pick-place-wall-v3",
    "stick-push-v3",
    "stick-pull-v3",
    "hammer-v3",
    "box-close-v3",
    "bin-picking-v3",
    "peg-unplug-side-v3",
    "assembly-v3",
    "soccer-v3",
    "disassemble-v3",
]

MAX_PATH = 500
ARM_JOINTS = [f"right_j{i}" for i in range(7)]
FINGER_JOINTS = ["r_close", "l_close"]
INFO_KEYS = [
    "near_object",
    "grasp_success",
    "grasp_reward",
    "in_place_reward",
    "obj_to_target",
    "unscaled_reward",
]
# Attributes stored under fixed key names (attribute -> key).
FIXED_ATTRS = {
    "obj_init_pos": "obj_init_pos",
    "_target_pos": "target_pos",
    "init_tcp": "init_tcp",
    "init_left_pad": "init_left_pad",
    "init_right_pad": "init_right_pad",
    "hand_init_pos": "hand_init_pos",
}
# Numeric attributes that carry no task information (or are stored elsewhere).
SKIP_ATTRS = {
    "data",
    "model",
    "curr_path_length",
    "num_resets",
    "current_seed",
    "width",
    "height",
    "camera_id",
    "_last_rand_vec",
    "_prev_obs",
    "prev_obs",
    "_last_stable_obs",
    "tcp_center",
    "touching_main_object",
}
# Base-class attributes read by evaluate_state/caging/step (always considered).
BASE_ATTRS = [
    "action_scale",
    "frame_skip",
    "hand_low",
    "hand_high",
    "mocap_low",
    "mocap_high",
    "max_path_length",
    "TARGET_RADIUS",
    "init_qpos",
    "init_qvel",
]


def versions() -> dict:
    out = {}
    for pkg in ("metaworld", "mujoco", "numpy", "scipy", "gymnasium"):
        try:
            out[pkg] = importlib.metadata.version(pkg)
        except importlib.metadata.PackageNotFoundError:
            out[pkg] = None
    out["python"] = sys.version.split()[0]
    out["platform"] = platform.platform()
    return out


def task_rand_vec(task) -> np.ndarray:
    return np.asarray(pickle.loads(task.data)["rand_vec"], dtype=np.float64)


def task_po(task) -> bool:
    return bool(pickle.loads(task.data)["partially_observable"])


def joint_layout(model) -> list[dict]:
    names = {
        mujoco.mjtJoint.mjJNT_FREE: "free",
        mujoco.mjtJoint.mjJNT_BALL: "ball",
        mujoco.mjtJoint.mjJNT_SLIDE: "slide",
        mujoco.mjtJoint.mjJNT_HINGE: "hinge",
    }
    out = []
    for j in range(model.njnt):
        jnt = model.joint(j)
        out.append(
            {
                "name": jnt.name,
                "type": names[int(jnt.type[0])],
                "qposadr": int(jnt.qposadr[0]),
                "dofadr": int(jnt.dofadr[0]),
                "body": model.body(int(jnt.bodyid[0])).name,
                "limited": bool(jnt.limited[0]),
                "range": [float(x) for x in jnt.range],
            }
        )
    return out


def candidate_attr_names(env) -> list[str]:
    """`self.<name>` references in the task class source (and its v3 parents)."""
    names: set[str] = set(BASE_ATTRS)
    for cls in type(env).__mro__:
        if cls is SawyerXYZEnv or not issubclass(cls, SawyerXYZEnv):
            continue
        try:
            src = inspect.getsource(cls)
        except (OSError, TypeError):
            continue
        names.update(re.findall(r"self\.([A-Za-z_][A-Za-z0-9_]*)", src))
    out = []
    for n in sorted(names):
        if n in SKIP_ATTRS or n in FIXED_ATTRS:
            continue
        try:
            cls_attr = inspect.getattr_static(env, n)
        except AttributeError:
            cls_attr = None
        if callable(cls_attr) or isinstance(cls_attr, (property, staticmethod, classmethod)):
            continue
        if hasattr(type(env), n) and isinstance(getattr(type(env), n), property):
            continue
        out.append(n)
    return out


def numeric_value(v):
    """Return a float64 ndarray for numeric scalars/small arrays, else None."""
    if v is None or isinstance(v, (str, bytes, dict)):
        return None
    if isinstance(v, (bool, int, float, np.number, np.bool_)):
        return np.asarray(float(v))
    if isinstance(v, (list, tuple)):
        try:
            v = np.asarray(v, dtype=np.float64)
        except (TypeError, ValueError):
            return None
    if isinstance(v, np.ndarray) and v.dtype.kind in "biuf" and 0 < v.size <= 64:
        return np.array(v, dtype=np.float64)
    return None


def read_attrs(env, names: list[str]) -> dict[str, np.ndarray]:
    out = {}
    for n in names:
        try:
            v = getattr(env, n)
        except Exception:  # noqa: BLE001 - attribute may not be set yet
            continue
        if n == "init_config" and isinstance(v, dict):
            for k, vv in v.items():
                a = numeric_value(vv)
                if a is not None:
                    out[f"init_config/{k}"] = a
            continue
        a = numeric_value(v)
        if a is not None:
            out[n] = a
    return out


def live_views(env, names: list[str]) -> list[str]:
    arrays = [env.data.xpos, env.data.site_xpos, env.data.geom_xpos, env.data.qpos,
              env.data.xquat, env.data.mocap_pos]
    live = []
    for n in names:
        v = getattr(env, n, None)
        if isinstance(v, np.ndarray) and any(np.shares_memory(v, a) for a in arrays):
            live.append(n)
    return live


def stack_ragged(dicts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Stack per-episode dicts; NaN-fill keys missing in some episodes."""
    keys = sorted(set().union(*[d.keys() for d in dicts]))
    out = {}
    for k in keys:
        shape = next(d[k].shape for d in dicts if k in d)
        rows = []
        for d in dicts:
            if k in d and d[k].shape == shape:
                rows.append(d[k])
            else:
                rows.append(np.full(shape, np.nan))
        out[k] = np.stack(rows)
    return out


def make_env(benchmark, name):
    env = benchmark.train_classes[name]()
    return env


def run_episode(env, policy, task, rng, p_random, n_store, attr_names):
    env.set_task(task)
    obs, _ = env.reset()
    consts = {
        "rand_vec": np.array(env._last_rand_vec, dtype=np.float64),
        "reset_obs": np.array(obs, dtype=np.float64),
        "reset_qpos": env.data.qpos.copy(),
        "reset_qvel": env.data.qvel.copy(),
        "reset_mocap_pos": env.data.mocap_pos[0].copy(),
        "reset_tcp": np.array(env.tcp_center, dtype=np.float64),
        "reset_left_pad": env.data.body("leftpad").xpos.copy(),
        "reset_right_pad": env.data.body("rightpad").xpos.copy(),
    }
    for attr, key in FIXED_ATTRS.items():
        a = numeric_value(getattr(env, attr, None))
        if a is not None:
            consts[key] = a
    attrs0 = read_attrs(env, attr_names)
    consts.update(attrs0)

    steps = {k: [] for k in ["obs", "action", "reward", "success", "tcp", "left_pad",
                             "right_pad", "qpos", "qvel", "mocap_pos", "target_pos_step"]
             + [f"info_{k}" for k in INFO_KEYS]}
    first_success = -1
    reward_types = set()
    for t in range(MAX_PATH):
        u = rng.random()
        a_rand = rng.uniform(-1.0, 1.0, size=4).astype(np.float32)
        a_pol = np.asarray(policy.get_action(obs), dtype=np.float32)
        action = a_rand if u < p_random else a_pol
        obs, reward, _term, _trunc, info = env.step(action)
        reward_types.add(type(reward).__name__)
        succ = float(info["success"])
        if succ > 0 and first_success < 0:
            first_success = t + 1
        if t < n_store:
            steps["obs"].append(np.array(obs, dtype=np.float64))
            steps["action"].append(action.astype(np.float64))
            steps["reward"].append(float(reward))
            steps["success"].append(succ)
            steps["tcp"].append(np.array(env.tcp_center, dtype=np.float64))
            steps["left_pad"].append(env.data.body("leftpad").xpos.copy())
            steps["right_pad"].append(env.data.body("rightpad").xpos.copy())
            steps["qpos"].append(env.data.qpos.copy())
            steps["qvel"].append(env.data.qvel.copy())
            steps["mocap_pos"].append(env.data.mocap_pos[0].copy())
            steps["target_pos_step"].append(np.array(env._target_pos, dtype=np.float64))
            for k in INFO_KEYS:
                steps[f"info_{k}"].append(float(info[k]))
        if t + 1 >= n_store and first_success > 0:
            break
    attrs1 = read_attrs(env, attr_names)
    changed = sorted(
        k for k in attrs0
        if k not in attrs1 or attrs0[k].shape != attrs1[k].shape
        or not np.array_equal(attrs0[k], attrs1[k], equal_nan=True)
    )
    steps = {k: np.asarray(v, dtype=np.float64) for k, v in steps.items()}
    return consts, steps, first_success, changed, sorted(reward_types)


def record_task(name, out_dir, n_episodes, n_steps, seed, p_random):
    t0 = time.time()
    mt1 = metaworld.MT1(name, seed=seed)
    tasks = mt1.train_tasks
    assert n_episodes <= len(tasks)
    env = make_env(mt1, name)
    policy = ENV_POLICY_MAP[name]()
    attr_names = candidate_attr_names(env)
    name_hash = zlib.crc32(name.encode())

    def rng_for(e):
        return np.random.default_rng([seed, name_hash, e])

    episodes = []
    for e in range(n_episodes):
        res = run_episode(env, policy, tasks[e], rng_for(e), p_random, n_steps, attr_names)
        episodes.append([res, p_random])

    def in_window(res):
        return res[2] > 0 and res[2] <= n_steps

    fallback = False
    if not any(in_window(ep[0]) for ep in episodes):
        fallback = True
        episodes[0] = [run_episode(env, policy, tasks[0], rng_for(0), 0.0, n_steps,
                                   attr_names), 0.0]

    live = live_views(env, list(FIXED_ATTRS) + attr_names)

    # Reset must not depend on the previous episode: compare with a fresh env.
    fresh = make_env(mt1, name)
    fresh.set_task(tasks[0])
    fresh_obs, _ = fresh.reset()
    reset_indep = bool(
        np.array_equal(fresh.data.qpos, episodes[0][0][0]["reset_qpos"])
        and np.array_equal(fresh.data.qvel, episodes[0][0][0]["reset_qvel"])
        and np.array_equal(fresh_obs, episodes[0][0][0]["reset_obs"])
    )
    fresh.close()

    consts = stack_ragged([ep[0][0] for ep in episodes])
    step_keys = episodes[0][0][1].keys()
    lengths = [ep[0][1]["reward"].shape[0] for ep in episodes]
    assert all(n == n_steps for n in lengths), (name, lengths)
    steps = {k: np.stack([ep[0][1][k] for ep in episodes]) for k in step_keys}

    extra_attr_keys = sorted(
        k for k in consts
        if k not in set(FIXED_ATTRS.values())
        and not k.startswith("reset_") and k != "rand_vec"
    )
    changed = sorted(set().union(*[set(ep[0][3]) for ep in episodes]))
    reward_types = sorted(set().union(*[set(ep[0][4]) for ep in episodes]))
    m = env.model
    meta = {
        "task": name,
        "env_class": type(env).__name__,
        "seed": seed,
        "benchmark": f"MT1({name!r}, seed={seed}).train_tasks[e] for episode e",
        "versions": versions(),
        "n_episodes": n_episodes,
        "n_steps_stored": n_steps,
        "p_random": [ep[1] for ep in episodes],
        "fallback_episode0_pure_scripted": fallback,
        "policy": type(policy).__name__,
        "action_note": ("policy output cast to float32, NOT clipped (env clips xyz "
                        "to [-1,1], MuJoCo clamps ctrl); random actions U[-1,1]^4 "
                        "float32; per-episode rng = np.random.default_rng([seed, "
                        "crc32(task), e]) drawing rng.random() then "
                        "rng.uniform(-1,1,4) every step"),
        "action_max_abs": float(np.max(np.abs(steps["action"]))),
        "first_success_step_note": ("1-based number of env.step calls when "
                                    "info['success'] first == 1, -1 if never in 500"),
        "nq": int(m.nq),
        "nv": int(m.nv),
        "nmocap": int(m.nmocap),
        "joints": joint_layout(m),
        "arm_qpos_adr": [int(m.joint(j).qposadr[0]) for j in ARM_JOINTS],
        "arm_dof_adr": [int(m.joint(j).dofadr[0]) for j in ARM_JOINTS],
        "finger_qpos_adr": [int(m.joint(j).qposadr[0]) for j in FINGER_JOINTS],
        "finger_dof_adr": [int(m.joint(j).dofadr[0]) for j in FINGER_JOINTS],
        "self_attr_names": extra_attr_keys,
        "live_view_attrs": live,
        "attrs_changed_during_episode": changed,
        "reward_python_types": reward_types,
        "hand_init_pos_dtype": str(np.asarray(env.hand_init_pos).dtype),
        "reset_history_independent": reset_indep,
        "model_file": os.path.basename(env.model_name),
    }
    arrays = {}
    arrays.update(steps)
    arrays.update(consts)
    arrays["first_success_step"] = np.array([ep[0][2] for ep in episodes], dtype=np.int64)
    arrays["p_random"] = np.array([ep[1] for ep in episodes], dtype=np.float64)
    arrays["task_index"] = np.arange(n_episodes, dtype=np.int64)
    arrays["partially_observable"] = np.array(bool(env._partially_observable))
    arrays["self_attr_names"] = np.array(extra_attr_keys, dtype=str)
    arrays["meta"] = np.array(json.dumps(meta, sort_keys=True))
    path = os.path.join(out_dir, f"{name}.npz")
    np.savez_compressed(path, **arrays)
    env.close()
    size = os.path.getsize(path)
    fs = arrays["first_success_step"].tolist()
    print(f"[traj] {name}: {size / 1024:.0f} KB, first_success={fs}, "
          f"p_random={arrays['p_random'].tolist()}, fallback={fallback}, "
          f"reset_indep={reset_indep}, {time.time() - t0:.1f}s", flush=True)
    return {"file": path, "size": size, "first_success_step": fs, "fallback": fallback,
            "stored_success": bool(steps["success"].max() > 0)}


def _previous(path, merge):
    """With --merge, what a shared file already holds (its npz arrays or JSON), else None."""
    if not merge or not os.path.exists(path):
        return None
    if path.endswith(".npz"):
        with np.load(path) as data:
            return dict(data)
    with open(path) as f:
        return json.load(f)


ML_BENCHMARKS = ("ML10", "ML25", "ML45")  # Meta-World's meta-learning benchmarks recorded at seed 42
MT_BENCHMARKS = ("MT10", "MT25", "MT50")  # and its multi-task ones


def record_benchmark_split(arrays, prefix, names_prefix, tasks, classes):
    """Adds one benchmark split's task vectors to `arrays`: `<prefix>/env_names` (the task list's env of
    every task, in order), `<prefix>/<env>` (that env's (50, k) vectors, in task-list order), and
    `<names_prefix>_env_names` / `_class_names` (the split's envs and their classes, in order)."""
    arrays[f"{prefix}/env_names"] = np.array([t.env_name for t in tasks], dtype=str)
    for env_name in classes:
        arrays[f"{prefix}/{env_name}"] = np.stack([task_rand_vec(t) for t in tasks if t.env_name == env_name])
    arrays[f"{names_prefix}_env_names"] = np.array(list(classes.keys()), dtype=str)
    arrays[f"{names_prefix}_class_names"] = np.array([c.__name__ for c in classes.values()], dtype=str)


def record_tasksets(names, out_dir, merge=False):
    t0 = time.time()
    arrays: dict[str, np.ndarray] = {}
    checks = {}
    previous = _previous(os.path.join(out_dir, "tasksets.npz"), merge)
    if previous is not None:  # keep the other tasks' vectors and checks; ML10/MT10 are recorded again
        checks.update(json.loads(str(previous.pop("meta")))["checks"])
        arrays.update(previous)
    for name in names:
        for s in (0, 42):
            ml1 = metaworld.ML1(name, seed=s)
            tr = np.stack([task_rand_vec(t) for t in ml1.train_tasks])
            te = np.stack([task_rand_vec(t) for t in ml1.test_tasks])
            arrays[f"ML1/{name}/seed{s}/train"] = tr
            arrays[f"ML1/{name}/seed{s}/test"] = te
            mt1 = metaworld.MT1(name, seed=s)
            mt = np.stack([task_rand_vec(t) for t in mt1.train_tasks])
            arrays[f"MT1/{name}/seed{s}/train"] = mt
            checks[f"{name}/seed{s}"] = {
                "MT1_train_equals_ML1_train": bool(np.array_equal(mt, tr)),
                "ML1_partially_observable": task_po(ml1.train_tasks[0]),
                "MT1_partially_observable": task_po(mt1.train_tasks[0]),
            }
        print(f"[tasksets] {name} done ({time.time() - t0:.0f}s)", flush=True)

    for label in ML_BENCHMARKS:  # train and test splits, goal hidden
        bench = getattr(metaworld, label)(seed=42)
        for split, tasks, classes in (("train", bench.train_tasks, bench.train_classes),
                                      ("test", bench.test_tasks, bench.test_classes)):
            record_benchmark_split(arrays, f"{label}/seed42/{split}", f"{label}/{split}", tasks, classes)
            checks[f"{label}/{split}_partially_observable"] = task_po(tasks[0])
    for label in MT_BENCHMARKS:  # one split, goal observable
        bench = getattr(metaworld, label)(seed=42)
        record_benchmark_split(arrays, f"{label}/seed42/train", f"{label}/train", bench.train_tasks,
                               bench.train_classes)
        checks[f"{label}_partially_observable"] = task_po(bench.train_tasks[0])
    # ML10 vs ML1 with the same seed (ML10 draws every env from one RNG stream).
    for env_name in map(str, arrays["ML10/train_env_names"]):
        k = f"ML1/{env_name}/seed42/train"
        if k in arrays:
            checks[f"ML10_train_{env_name}_equals_ML1_seed42"] = bool(
                np.array_equal(arrays[k], arrays[f"ML10/seed42/train/{env_name}"]))
    meta = {
        "versions": versions(),
        "note": ("rand_vec = pickle.loads(task.data)['rand_vec']; ML1 test uses seed+1; "
                 "ML10/ML25/ML45 train and test and MT10/MT25/MT50 all use seed 42; rows are in task-list order"),
        "checks": checks,
    }
    arrays["meta"] = np.array(json.dumps(meta, sort_keys=True))
    path = os.path.join(out_dir, "tasksets.npz")
    np.savez_compressed(path, **arrays)
    print(f"[tasksets] {path}: {os.path.getsize(path) / 1024:.0f} KB, "
          f"{time.time() - t0:.0f}s", flush=True)


def expert_first_success(env, policy, obs, noise=None) -> int:
    """Plays `policy` (plus `noise` (MAX_PATH, 4), if given, added in float64) from `obs`, the env just
    reset; returns the 1-based step of the first success, or -1 if none within MAX_PATH steps."""
    for t in range(MAX_PATH):
        action = np.asarray(policy.get_action(obs), np.float64)
        if noise is not None:
            action = action + noise[t]
        obs, _r, _te, _tr, info = env.step(np.asarray(action, np.float32))
        if info["success"] > 0:
            return t + 1
    return -1


def scripted_success(names, out_dir, n_tasks=20, task_seed=0, path_name="scripted_success.json", merge=False):
    t0 = time.time()
    result = {
        "meta": {
            "versions": versions(),
            "protocol": (f"MT1(task, seed={task_seed}).train_tasks[:{n_tasks}], goal "
                         "observable, scripted policy from metaworld.policies (float32, "
                         "unclipped), <= 500 steps, episode ends at first success"),
            "first_success_step_note": "1-based number of env.step calls",
        },
        "tasks": {},
    }
    for name in names:
        mt1 = metaworld.MT1(name, seed=task_seed)
        env = make_env(mt1, name)
        policy = ENV_POLICY_MAP[name]()
        steps = []
        for task in mt1.train_tasks[:n_tasks]:
            env.set_task(task)
            obs, _ = env.reset()
            steps.append(expert_first_success(env, policy, obs))
        env.close()
        ok = [s for s in steps if s > 0]
        result["tasks"][name] = {
            "policy": type(policy).__name__,
            "n_episodes": n_tasks,
            "success_rate": len(ok) / n_tasks,
            "mean_first_success_step": float(np.mean(ok)) if ok else None,
            "min_first_success_step": int(min(ok)) if ok else None,
            "max_first_success_step": int(max(ok)) if ok else None,
            "first_success_steps": steps,
        }
        print(f"[scripted] {name}: success {len(ok)}/{n_tasks}, "
              f"mean step {result['tasks'][name]['mean_first_success_step']} "
              f"({time.time() - t0:.0f}s)", flush=True)
    path = os.path.join(out_dir, path_name)
    previous = _previous(path, merge)
    if previous is not None:
        result["tasks"] = {**previous["tasks"], **result["tasks"]}
    with open(path, "w") as f:
        json.dump(result, f, indent=1, sort_keys=True)
    return result


def settle(names, out_dir, n_tasks=5, merge=False):
    result = {
        "meta": {
            "versions": versions(),
            "protocol": (f"MT1(task, seed=0).train_tasks[:{n_tasks}]; values read right "
                         "after env.reset(); arm/finger joints addressed by joint name "
                         "(coffee-push has the mug free joint first)"),
        },
        "tasks": {},
    }
    for name in names:
        mt1 = metaworld.MT1(name, seed=0)
        env = make_env(mt1, name)
        m = env.model
        qa = [int(m.joint(j).qposadr[0]) for j in ARM_JOINTS]
        va = [int(m.joint(j).dofadr[0]) for j in ARM_JOINTS]
        qf = [int(m.joint(j).qposadr[0]) for j in FINGER_JOINTS]
        vf = [int(m.joint(j).dofadr[0]) for j in FINGER_JOINTS]
        recs = []
        for task in mt1.train_tasks[:n_tasks]:
            env.set_task(task)
            env.reset()
            d = env.data
            recs.append({
                "arm_qpos": d.qpos[qa].tolist(),
                "finger_qpos": d.qpos[qf].tolist(),
                "arm_qvel": d.qvel[va].tolist(),
                "finger_qvel": d.qvel[vf].tolist(),
                "hand_pos": d.body("hand").xpos.tolist(),
                "tcp": np.asarray(env.tcp_center).tolist(),
                "mocap_pos": d.mocap_pos[0].tolist(),
                "init_tcp": np.asarray(env.init_tcp).tolist(),
                "left_pad": d.body("leftpad").xpos.tolist(),
                "right_pad": d.body("rightpad").xpos.tolist(),
                "arm_qvel_norm": float(np.linalg.norm(d.qvel[va])),
            })
        env.close()
        dev = {k: float(np.max(np.abs(np.array([r[k] for r in recs]) - np.array(recs[0][k]))))
               for k in recs[0]}
        result["tasks"][name] = {
            "hand_init_pos": np.asarray(env.hand_init_pos, dtype=np.float64).tolist(),
            "hand_init_pos_dtype": str(np.asarray(env.hand_init_pos).dtype),
            "arm_qpos_adr": qa,
            "finger_qpos_adr": qf,
            "arm_dof_adr": va,
            "finger_dof_adr": vf,
            "state_task0": recs[0],
            f"max_abs_dev_over_{n_tasks}_tasks": dev,
        }
        print(f"[settle] {name}: hand {np.round(recs[0]['hand_pos'], 4).tolist()} "
              f"max dev arm_qpos {dev['arm_qpos']:.2e}", flush=True)
    path = os.path.join(out_dir, "settle.json")
    previous = _previous(path, merge)
    if previous is not None:
        result["tasks"] = {**previous["tasks"], **result["tasks"]}
    with open(path, "w") as f:
        json.dump(result, f, indent=1, sort_keys=True)


PUSH_ON_X = 0.098  # m, drawer x of the push-on episode (one of the 17 ML1 test goals of RESULTS §12 at x >= 0.036)
PUSH_ON_ACTION = (0.0, 1.0, -0.5, 0.0)  # after the first success: +y at full speed, -z at half


def record_push_on(out_dir, seed=0):
    """drawer-close-v3 with a policy that keeps pushing into the shut drawer (see the module docstring)."""
    name = "drawer-close-v3"
    mt1 = metaworld.MT1(name, seed=seed)
    env = make_env(mt1, name)
    data = pickle.loads(mt1.train_tasks[0].data)
    data["rand_vec"] = np.array([PUSH_ON_X, 0.9, 0.0])
    env.set_task(metaworld.Task(env_name=name, data=pickle.dumps(data)))
    obs, _ = env.reset()
    assert np.allclose(env._last_rand_vec, data["rand_vec"]), env._last_rand_vec
    policy = ENV_POLICY_MAP[name]()
    qadr = int(env.model.joint("goal_slidey").qposadr[0])
    push = np.asarray(PUSH_ON_ACTION, dtype=np.float32)
    steps = {k: [] for k in ("action", "hand", "obs", "drawer_q", "reward", "success")}
    first = -1
    for t in range(MAX_PATH):
        action = push if first > 0 else np.asarray(policy.get_action(obs), dtype=np.float32)
        obs, reward, _term, _trunc, info = env.step(action)
        if info["success"] > 0 and first < 0:
            first = t + 1
        for k, v in (("action", action), ("hand", obs[0:3]), ("obs", obs), ("drawer_q", env.data.qpos[qadr]),
                     ("reward", reward), ("success", info["success"])):
            steps[k].append(np.array(v, dtype=np.float64))
    env.close()
    meta = {"task": name, "versions": versions(), "seed": seed, "rand_vec": data["rand_vec"].tolist(),
            "policy": type(policy).__name__, "push_on_action": list(PUSH_ON_ACTION),
            "protocol": ("MT1(task, seed).train_tasks[0] with rand_vec replaced (goal observable); scripted "
                         "policy (float32, unclipped) until the first success, then push_on_action to step 500")}
    arrays = {k: np.stack(v) for k, v in steps.items()}
    arrays.update(rand_vec=data["rand_vec"], first_success_step=np.array(first), meta=np.array(json.dumps(meta)))
    path = os.path.join(out_dir, f"{name}_push_on.npz")
    np.savez_compressed(path, **arrays)
    print(f"[push_on] {path}: first success {first}, final hand {np.round(arrays['hand'][-1], 4).tolist()}, "
          f"drawer q {arrays['drawer_q'][-1]:.4f}", flush=True)


# The housing-push episode of handle-pull-v3 (see the module docstring): waypoint relative to the housing (m)
# and the constant push that follows it.
HOUSING_PUSH_WAYPOINT = (0.16, 0.0, 0.12)  # x, y from the housing (16 cm to its +x side, its y); z absolute
HOUSING_PUSH_ACTION = (-1.0, 0.0, 0.0, 1.0)  # full speed -x, fingers closed
HOUSING_PUSH_STEPS = (100, 60)  # steps to the waypoint, steps of the push


def record_housing_push(out_dir, seed=0):
    """handle-pull-v3: the hand driven against the side of the handle's housing (see the module docstring)."""
    name = "handle-pull-v3"
    mt1 = metaworld.MT1(name, seed=seed)
    env = make_env(mt1, name)
    env.set_task(mt1.train_tasks[0])
    obs, _ = env.reset()
    box = np.asarray(env._last_rand_vec, dtype=np.float64)
    waypoint = np.array(HOUSING_PUSH_WAYPOINT) + np.array([box[0], box[1], 0.0])
    steps = {k: [] for k in ("action", "hand")}
    to_waypoint, pushing = HOUSING_PUSH_STEPS
    for t in range(to_waypoint + pushing):
        if t < to_waypoint:  # a proportional controller to the waypoint, clipped as the env clips
            action = np.clip(np.r_[(waypoint - obs[0:3]) * 10.0, 1.0], -1.0, 1.0).astype(np.float32)
        else:
            action = np.asarray(HOUSING_PUSH_ACTION, dtype=np.float32)
        obs, _reward, _term, _trunc, _info = env.step(action)
        steps["action"].append(np.array(action, dtype=np.float64))
        steps["hand"].append(np.array(obs[0:3], dtype=np.float64))
    env.close()
    meta = {"task": name, "versions": versions(), "seed": seed, "rand_vec": box.tolist(), "waypoint": waypoint.tolist(),
            "push_action": list(HOUSING_PUSH_ACTION), "steps": list(HOUSING_PUSH_STEPS),
            "protocol": ("MT1(task, seed).train_tasks[0] (goal observable); to the waypoint by action = "
                         "clip(10 (waypoint - hand), -1, 1) with the fingers closed, then push_action")}
    arrays = {k: np.stack(v) for k, v in steps.items()}
    arrays.update(rand_vec=box, meta=np.array(json.dumps(meta)))
    path = os.path.join(out_dir, f"{name}_housing_push.npz")
    np.savez_compressed(path, **arrays)
    print(f"[housing_push] {path}: hand at the waypoint {np.round(arrays['hand'][to_waypoint - 1], 4).tolist()}, "
          f"after the push {np.round(arrays['hand'][-1], 4).tolist()}", flush=True)


NOISY_SIGMA = 0.1  # std of the Gaussian action noise of the noisy-expert protocol (issue 19 item 5)
# The noisy-expert task sets: (family, set name, task vectors or None for MT1(family, 0).train_tasks[:n], noise
# std). "issue19": the one push task of GitHub issue 19 item 5 (object (0.066, 0.694), goal (-0.054, 0.866))
# that failed in ours under noise, run with 20 noise draws (episode e draws noise e). "mt1-sigma1": noise of
# std 1 (the action's whole range), under which the fingers meet the handle's housing and slip on its grip
# as an exploring policy's do (benchmarks/RESULTS.md §15).
ISSUE19_PUSH = (0.066, 0.694, 0.02, -0.054, 0.866, 0.015)
NOISY_SETS = (
    ("push-v3", "mt1", None, NOISY_SIGMA),
    ("push-v3", "issue19", ISSUE19_PUSH, NOISY_SIGMA),
    ("shelf-place-v3", "mt1", None, NOISY_SIGMA),
    ("handle-pull-v3", "mt1-sigma1", None, 1.0),
)


def noisy_expert_noise(name, e, seed=0, sigma=NOISY_SIGMA, steps=MAX_PATH):
    """The pre-drawn action noise of episode `e`: (steps, 4) float64, N(0, sigma), same in both simulators."""
    return np.random.default_rng([seed, zlib.crc32(name.encode()), e]).normal(0.0, sigma, size=(steps, 4))


def noisy_expert(names, out_dir, n_tasks=20, task_seed=0, noise_seed=0, path_name="noisy_expert.json", merge=False):
    """The scripted expert with pre-drawn Gaussian action noise on NOISY_SETS (see the module docstring).

    With `merge` the sets of the families not in `names` are kept from the existing file."""
    t0 = time.time()
    path = os.path.join(out_dir, path_name)
    kept = {}
    if merge and os.path.exists(path):
        with open(path) as f:
            kept = {k: v for k, v in json.load(f)["sets"].items() if v["task"] not in names}
    result = {
        "meta": {
            "versions": versions(),
            "sigma": NOISY_SIGMA,
            "noise_seed": noise_seed,
            "task_seed": task_seed,
            "protocol": (f"episode e of a set: task vector rand_vec[e] (set 'mt1': MT1(task, seed={task_seed})."
                         f"train_tasks[:{n_tasks}]; otherwise one fixed vector), goal observable; action = "
                         "float32(policy(obs) + noise[t]) passed unclipped, noise = np.random.default_rng("
                         "[noise_seed, crc32(task), e]).normal(0, sigma, (500, 4)) with the set's sigma (meta's "
                         "sigma where a set names none); <= 500 steps, success at any step (the episode ends at "
                         "the first success)"),
            "first_success_step_note": "1-based number of env.step calls, -1 if never in 500",
        },
        "sets": kept,
    }
    for name, set_name, vector, sigma in NOISY_SETS:
        if name not in names:
            continue
        mt1 = metaworld.MT1(name, seed=task_seed)
        env = make_env(mt1, name)
        policy = ENV_POLICY_MAP[name]()
        steps, vecs, noise_sums = [], [], []
        for e in range(n_tasks):
            task = mt1.train_tasks[e]
            if vector is not None:
                data = pickle.loads(task.data)
                data["rand_vec"] = np.asarray(vector, dtype=np.float64)
                task = metaworld.Task(env_name=name, data=pickle.dumps(data))
            noise = noisy_expert_noise(name, e, noise_seed, sigma)
            env.set_task(task)
            obs, _ = env.reset()
            vecs.append(np.asarray(env._last_rand_vec, dtype=np.float64).tolist())
            noise_sums.append(float(np.abs(noise).sum()))
            steps.append(expert_first_success(env, policy, obs, noise))
        env.close()
        ok = [s for s in steps if s > 0]
        result["sets"][f"{name}/{set_name}"] = {
            "task": name,
            "policy": type(policy).__name__,
            "n_episodes": n_tasks,
            "sigma": sigma,
            "success_rate": len(ok) / n_tasks,
            "first_success_steps": steps,
            "rand_vec": vecs,
            "noise_abs_sum": noise_sums,
        }
        print(f"[noisy] {name}/{set_name}: success {len(ok)}/{n_tasks}, steps {steps} ({time.time() - t0:.0f}s)",
              flush=True)
    with open(path, "w") as f:
        json.dump(result, f, indent=1, sort_keys=True)
    return result

def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", nargs="+", default=ALL_TASKS,
                   help="task names (default: all %d)" % len(ALL_TASKS))
    p.add_argument("--out", default=os.path.join(REPO_ROOT, "tests", "data", "metaworld"))
    p.add_argument("--episodes", type=int, default=4)
    p.add_argument("--steps", type=int, default=150, help="stored steps per episode")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--p-random", type=float, default=0.3)
    p.add_argument("--scripted-episodes", type=int, default=20)
    p.add_argument("--only", nargs="+",
                   choices=["trajectories", "tasksets", "scripted", "settle", "push_on", "noisy_expert", "housing_push"],
                   default=["trajectories", "tasksets", "scripted", "settle", "push_on"])
    p.add_argument("--merge", action="store_true",
                   help="keep the other tasks' entries of the shared files (tasksets.npz, scripted_success.json, "
                        "settle.json, noisy_expert.json) instead of rewriting them for exactly --tasks")
    args = p.parse_args(argv)
    for t in args.tasks:
        if t not in ENV_POLICY_MAP:
            p.error(f"unknown task {t}")
    os.makedirs(args.out, exist_ok=True)
    summary = {}
    if "trajectories" in args.only:
        for name in args.tasks:
            summary[name] = record_task(name, args.out, args.episodes, args.steps,
                                        args.seed, args.p_random)
    if "tasksets" in args.only:
        record_tasksets(args.tasks, args.out, args.merge)
    if "scripted" in args.only:
        scripted_success(args.tasks, args.out, n_tasks=args.scripted_episodes, merge=args.merge)
    if "settle" in args.only:
        settle(args.tasks, args.out, merge=args.merge)
    if "push_on" in args.only and "drawer-close-v3" in args.tasks:
        record_push_on(args.out, args.seed)
    if "housing_push" in args.only and "handle-pull-v3" in args.tasks:
        record_housing_push(args.out, args.seed)
    if "noisy_expert" in args.only:
        noisy_expert(args.tasks, args.out, n_tasks=args.scripted_episodes, merge=args.merge)
    if summary:
        total = sum(v["size"] for v in summary.values())
        print(f"trajectory files: {total / 1024:.0f} KB total")
        bad = [k for k, v in summary.items() if not v["stored_success"]]
        if bad:
            print("WARNING: no stored success for", bad)


if __name__ == "__main__":
    main()
