"""Our env's side: replays the Meta-World action sequences of mw_traj.npz open loop (same task vector, goal
observable) and compares.  Usage: python ours_replay.py REPO_ROOT TAG  (REPO_ROOT: this repository, ".", or a scratch copy of it)."""
import os

PROBE_DIR = os.environ.get("HANDLE_PROBE_DIR", "runs/handle_probe")  # where the probe reads and writes
import json
import sys
import time

import numpy as np

repo, tag = sys.argv[1], sys.argv[2]
sys.path.insert(0, repo)
import envs; print("envs from", envs.__file__)
envs.runtime.configure(compile_cache=None)
import jax
import jax.numpy as jnp

mw = dict(np.load(os.path.join(PROBE_DIR, "mw_traj.npz"), allow_pickle=True))
sel = np.arange(len(mw["kind"]))
if len(sys.argv) > 3:
    sel = np.array([i for i, k in enumerate(mw["kind"]) if k in sys.argv[3].split(",")])
name = "handle-pull-v3"
env = envs.make(name)
qadr = env.qpos_address("handle_slide")
m = env.mj_model
tasks = envs.make_tasks(name, mw["rand_vec"][sel, :3], goal_observable=True)
acts = jnp.asarray(mw["action"][sel], jnp.float32)  # (N, T, 4)
N = len(sel)

def geom_name(g):
    return m.geom(int(g)).name or f"{m.body(m.geom_bodyid[int(g)]).name}:{int(g)}"

@jax.jit
def run(tasks, acts):
    state = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(0), N), tasks)
    def body(state, a):
        state = jax.vmap(env.step)(state, a)
        c = state.data._impl.contact if hasattr(state.data, "_impl") else state.data.contact
        out = dict(obs=state.obs, reward=state.reward, success=state.info["success"], q=state.data.qpos[:, qadr],
                   hand=state.obs[:, :3], cdist=c.dist, cgeom=c.geom)
        return state, out
    state0 = state
    _, traj = jax.lax.scan(body, state, jnp.swapaxes(acts, 0, 1))
    return state0.obs, jax.tree.map(lambda x: jnp.swapaxes(x, 0, 1), traj), state0.data.qpos[:, qadr]

t0 = time.time()
reset_obs, traj, reset_q = jax.block_until_ready(run(tasks, acts))
print(f"ours: {N} trajectories x {acts.shape[1]} steps in {time.time()-t0:.1f}s", flush=True)
traj = {k: np.asarray(v) for k, v in traj.items()}
# contact pairs of our scene (static list: the pairs' geoms)
cgeom = traj.pop("cgeom").reshape(-1, traj["cdist"].shape[-1], 2).max(0)
pair_names = [" | ".join(sorted([geom_name(a), geom_name(b)])) for a, b in cgeom]
rows, contacts = [], {}
for j, i in enumerate(sel):
    kind = str(mw["kind"][i])
    hz_mw, hz_us = mw["obs"][i][:, 6], traj["obs"][j][:, 6]
    dh = np.abs(hz_mw - hz_us)
    dhand = np.linalg.norm(mw["obs"][i][:, :3] - traj["hand"][j], axis=1)
    dq = np.abs(mw["q"][i] - traj["q"][j])
    div = np.where((dh > 0.01) | (dhand > 0.01))[0]
    rows.append(dict(kind=kind, task=int(mw["task"][i]), seed=int(mw["seed"][i]),
                     reset_dobs=float(np.abs(mw["reset_obs"][i] - np.asarray(reset_obs)[j]).max()),
                     max_dhz=float(dh.max()), max_dq=float(dq.max()), max_dhand=float(dhand.max()),
                     R_mw=float(mw["reward"][i].sum()), R_us=float(traj["reward"][j].sum()),
                     succ_mw=float(mw["success"][i].max()), succ_us=float(traj["success"][j].max()),
                     first_succ_mw=int(np.argmax(mw["success"][i] > 0) + 1) if mw["success"][i].max() > 0 else -1,
                     first_succ_us=int(np.argmax(traj["success"][j] > 0) + 1) if traj["success"][j].max() > 0 else -1,
                     qmax_mw=float(mw["q"][i].max()), qmax_us=float(traj["q"][j].max()),
                     first_div=int(div[0] + 1) if len(div) else -1,
                     first_div_what=("handle" if dh[div[0]] > 0.01 else "hand") if len(div) else ""))
    kc = contacts.setdefault(kind, {})
    active = traj["cdist"][j] < 0  # (T, ncon)
    for p, pn in enumerate(pair_names):
        n = int(active[:, p].sum())
        if n:
            kc[pn] = kc.get(pn, 0) + n
json.dump(dict(rows=rows, contacts=contacts, pairs=sorted(set(pair_names)), pair_order=pair_names), open(f"{PROBE_DIR}/ours_{tag}.json", "w"), indent=1)
np.savez_compressed(f"{PROBE_DIR}/ours_{tag}.npz", sel=sel, **traj)
print(f"{'kind':28s} {'task':>4s} {'sd':>2s} {'max|dhz|':>8s} {'max|dq|':>8s} {'max|dhand|':>10s} {'R_mw':>7s} {'R_us':>7s} {'succ mw/us':>10s} {'1st succ':>9s} {'qmax mw/us':>13s} {'div>1cm':>8s}")
for r in rows:
    print(f"{r['kind']:28s} {r['task']:4d} {r['seed']:2d} {r['max_dhz']:8.4f} {r['max_dq']:8.4f} {r['max_dhand']:10.4f} {r['R_mw']:7.1f} {r['R_us']:7.1f} "
          f"{r['succ_mw']:4.0f}/{r['succ_us']:<4.0f} {r['first_succ_mw']:4d}/{r['first_succ_us']:<4d} {r['qmax_mw']:6.3f}/{r['qmax_us']:<6.3f} {r['first_div']:5d} {r['first_div_what']}")
print("reset obs max diff", max(r["reset_dobs"] for r in rows))
