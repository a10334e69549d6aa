"""Real Meta-World (metaworld 3.1.1, mujoco 3.3.0; a Meta-World venv as in scripts/record_metaworld_reference.py) side of the handle-pull probe.

Runs exploratory trajectories on MT1('handle-pull-v3', seed=0).train_tasks[0..NT-1] (goal observable), records
the float32 actions passed to env.step, per-step obs/reward/success/handle q/hand, and every contact
(geom pair, world z force on the handle) after each env step.  Output: $HANDLE_PROBE_DIR/mw_traj.npz (default runs/handle_probe) and
mw_contacts.json.
"""
import os

PROBE_DIR = os.environ.get("HANDLE_PROBE_DIR", "runs/handle_probe")  # where the probe reads and writes
import json
import warnings
import zlib

import numpy as np

warnings.filterwarnings("ignore")
import metaworld
import mujoco
from metaworld.policies import SawyerHandlePullV3Policy

NT = 3
T = 500
OUT = PROBE_DIR
mt = metaworld.MT1("handle-pull-v3", seed=0)
env = mt.train_classes["handle-pull-v3"]()
m, d = env.model, env.data
QADR = m.jnt_qposadr[m.body("handle_link").jntadr[0]]
HANDLE_BODY = m.body("handle_link").id
GNAME = {27: "right_hand(mesh)", 25: "right_l6(mesh)", 38: "hdlprs_hull1(+x side)", 39: "hdlprs_hull2(-x side)",
         40: "hdlprs_hull3(centre)", 41: "hdlprs_frontbox", 44: "handle_lever(box)", 45: "handle_grip(cylinder)", 3: "table", 0: "floor"}
def gname(g):
    return GNAME.get(g) or m.geom(g).name or f"{m.body(m.geom_bodyid[g]).name}:{g}"

def grip_center(obs):  # handleRight = grip centre + (0.05, 0, 0.014)
    return obs[4:7] + np.array([-0.05, 0.0, -0.014])

# ---------------------------------------------------------------- strategies: phases of (target(G, hand), effort, tol, max_steps)
def P(dx, dy, z_abs=None, dz=None):
    def f(G, hand):
        z = z_abs if z_abs is not None else G[2] + dz
        return np.array([G[0] + dx, G[1] + dy, z])
    return f
def push(v):  # constant velocity action
    return ("push", np.asarray(v, float))

STRATS = {
    # expert path with the gripper open instead of closed
    "expert_open": None,
    # straddle the grip from above with open fingers, close on it, lift
    "straddle_close_lift": [(P(0, 0, 0.25), -1, 0.01, 80), (P(0, 0, 0.05), -1, 0.01, 60), (P(0, 0, 0.05), 1, None, 25), (P(0, 0, 0.35), 1, 0.01, 150)],
    # straddle with open fingers, push down to the mocap floor, then straight up still open (palm between fingers)
    "straddle_open_up": [(P(0, 0, 0.25), -1, 0.01, 80), (push([0, 0, -1]), -1, None, 40), (push([0, 0, 1]), -1, None, 200)],
    # hand below the grip, gripper closed: come in low from the front under the grip, push straight up
    "under_grip_closed_up": [(P(0, -0.15, 0.25), 1, 0.01, 80), (P(0, -0.15, 0.05), 1, 0.01, 60), (P(0, 0.0, 0.05), 1, 0.01, 60), (push([0, 0, 1]), 1, None, 200)],
    "under_grip_open_up": [(P(0, -0.15, 0.25), -1, 0.01, 80), (P(0, -0.15, 0.05), -1, 0.01, 60), (P(0, 0.0, 0.05), -1, 0.01, 60), (push([0, 0, 1]), -1, None, 200)],
    # fingertips under the grip's front edge, lifting while pressing forward (scoop)
    "front_fingertip_scoop": [(P(0, -0.08, 0.25), 1, 0.01, 80), (P(0, -0.08, 0.055), 1, 0.01, 60), (P(0, -0.03, 0.055), 1, 0.01, 40), (push([0, 0.3, 1]), 1, None, 200)],
    "front_fingertip_scoop_open": [(P(0, -0.08, 0.25), -1, 0.01, 80), (P(0, -0.08, 0.055), -1, 0.01, 60), (P(0, -0.03, 0.055), -1, 0.01, 40), (push([0, 0.3, 1]), -1, None, 200)],
    # push up under the lever box: come in from the +x side at low height, slide under, push up
    "under_lever_side_up": [(P(0.15, 0.085, 0.25), 1, 0.01, 80), (P(0.15, 0.085, 0.05), 1, 0.01, 60), (P(0.0, 0.085, 0.05), 1, 0.01, 60), (push([0, 0, 1]), 1, None, 200)],
    # capsule-cap region: fingers just beyond the cylinder's flat end (x = G.x + 0.08), lift
    "grip_end_lift": [(P(0.08, 0, 0.25), 1, 0.01, 80), (P(0.08, 0, 0.05), 1, 0.01, 60), (push([0, 0, 1]), 1, None, 200)],
    # press down on top of the grip, then pull away up
    "press_top": [(P(0, 0, 0.25), 1, 0.01, 80), (push([0, 0, -1]), 1, None, 150), (push([0, 0, 1]), 1, None, 100)],
    # sweep through the housing at two heights, then push into it from the front
    "sweep_housing": [(P(-0.25, 0.2, 0.25), 1, 0.01, 80), (P(-0.25, 0.2, 0.08), 1, 0.01, 40), (push([1, 0, 0]), 1, None, 50),
                      (P(0.25, 0.1, 0.15), 1, 0.01, 40), (push([-1, 0, 0]), 1, None, 50), (P(0, -0.05, 0.1), 1, 0.01, 60), (push([0, 1, 0]), 1, None, 60), (push([0, 0, 1]), 1, None, 60)],
    # push into the housing low and lift there (fingers under the lever/in the housing)
    "into_housing_lift": [(P(0, -0.08, 0.25), 1, 0.01, 80), (P(0, -0.08, 0.05), 1, 0.01, 60), (push([0, 1, 0]), 1, None, 60), (push([0, 0.5, 1]), 1, None, 150)],
}

def run_phases(phases, rng_noise=None):
    pass

def rollout(task_i, kind, seed):
    env.set_task(mt.train_tasks[task_i])
    obs, _ = env.reset()
    rec = {k: [] for k in ("action", "obs", "reward", "success", "q", "hand", "tcp", "mocap")}
    contacts = {}
    percon = []
    reset = dict(obs=obs.copy(), q=float(d.qpos[QADR]), rand_vec=env._last_rand_vec.copy(), qpos=d.qpos.copy())
    policy = SawyerHandlePullV3Policy()
    rng = np.random.default_rng([seed, zlib.crc32(kind.encode()), task_i])
    phase, in_phase = 0, 0
    strat = STRATS.get(kind)
    for t in range(T):
        if kind.startswith("noise"):
            sigma = float(kind.split("_")[1])
            a = (np.asarray(policy.get_action(obs), np.float64) + rng.normal(0, sigma, 4)).astype(np.float32)
        elif kind == "expert":
            a = np.asarray(policy.get_action(obs), np.float32)
        elif kind == "expert_open":
            a = np.asarray(policy.get_action(obs), np.float32); a[3] = -1
        elif kind == "uniform":
            a = rng.uniform(-1, 1, 4).astype(np.float32)
        else:
            G, hand = grip_center(obs), obs[:3]
            if phase >= len(strat):
                a = np.array([0, 0, 0, strat[-1][1]], np.float32)
            else:
                tgt, eff, tol, mx = strat[phase]
                if isinstance(tgt, tuple):
                    a = np.r_[tgt[1], eff].astype(np.float32)
                    done = False
                else:
                    goal = tgt(G, hand)
                    a = np.r_[np.clip(15 * (goal - hand), -1, 1), eff].astype(np.float32)
                    done = tol is not None and np.linalg.norm(goal - hand) < tol
                in_phase += 1
                if done or in_phase >= mx:
                    phase, in_phase = phase + 1, 0
        q0 = d.qpos[QADR]
        obs, r, trunc, term, info = env.step(a)
        dq = d.qpos[QADR] - q0
        percon.append(sorted({" | ".join(sorted([gname(int(c.geom1)), gname(int(c.geom2))])) for c in d.contact[:d.ncon]}) if d.ncon else [])
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            key = " | ".join(sorted([gname(g1), gname(g2)]))
            f6 = np.zeros(6); mujoco.mj_contactForce(m, d, i, f6)
            fw = c.frame.reshape(3, 3).T @ f6[:3]  # force of geom1 on geom2, world
            fz = 0.0
            if m.geom_bodyid[g2] == HANDLE_BODY: fz += fw[2]
            if m.geom_bodyid[g1] == HANDLE_BODY: fz -= fw[2]
            e = contacts.setdefault(key, [0, 0.0, 0, 0.0])
            e[0] += 1; e[1] += fz; e[2] += int(dq > 1e-5 and fz > 0); e[3] = max(e[3], fz)
        rec["action"].append(a); rec["obs"].append(obs.copy()); rec["reward"].append(r); rec["success"].append(info["success"])
        rec["q"].append(d.qpos[QADR]); rec["hand"].append(d.body("hand").xpos.copy()); rec["tcp"].append(env.tcp_center.copy()); rec["mocap"].append(d.mocap_pos[0].copy())
    rec = {k: np.asarray(v) for k, v in rec.items()}; rec["percon"] = percon
    return reset, rec, contacts

KINDS = ["expert", "noise_0.3", "noise_0.5", "noise_1.0", "uniform"] + list(STRATS)
SEEDS = {"noise_0.3": 3, "noise_0.5": 3, "noise_1.0": 3, "uniform": 3}
if __name__ == "__main__":
    out = {k: [] for k in ("percon", "kind", "task", "seed", "rand_vec", "reset_obs", "reset_q", "action", "obs", "reward", "success", "q", "hand", "tcp", "mocap")}
    allc = {}
    for kind in KINDS:
        for task_i in range(NT):
            for seed in range(SEEDS.get(kind, 1)):
                reset, rec, contacts = rollout(task_i, kind, seed)
                out["kind"].append(kind); out["task"].append(task_i); out["seed"].append(seed)
                out["rand_vec"].append(reset["rand_vec"]); out["reset_obs"].append(reset["obs"]); out["reset_q"].append(reset["q"])
                for k, v in rec.items(): out[k].append(v)
                kc = allc.setdefault(kind, {})
                for key, e in contacts.items():
                    a = kc.setdefault(key, [0, 0.0, 0, 0.0, 0]); a[0] += e[0]; a[1] += e[1]; a[2] += e[2]; a[3] = max(a[3], e[3]); a[4] += 1
                print(kind, task_i, seed, "q_max %.4f" % rec["q"].max(), "succ", rec["success"].max(), "R %.1f" % rec["reward"].sum(), flush=True)
    os.makedirs(OUT, exist_ok=True)
    import pickle; pickle.dump(out.pop("percon"), open(f"{OUT}/mw_percon.pkl", "wb"))
    np.savez_compressed(f"{OUT}/mw_traj.npz", **{k: np.asarray(v) for k, v in out.items()})
    json.dump({kind: {key: dict(steps=e[0], sum_handle_fz=e[1], steps_lifting=e[2], max_handle_fz=e[3], episodes=e[4]) for key, e in kc.items()} for kind, kc in allc.items()},
              open(f"{OUT}/mw_contacts.json", "w"), indent=1)
