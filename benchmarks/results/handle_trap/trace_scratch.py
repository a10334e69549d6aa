# Scratch (eighteenth session): the exported mean-action policy traced in Meta-World, 4 goals, every 15 steps.
# /path/mwvenv/bin/python trace_scratch.py runs/s18/hpull-old-policy.npz 150   (sys.path names the checkout it ran from)
import sys, json, pickle, numpy as np
sys.path.insert(0, "/work/main/scripts")
import score_in_metaworld as s
import metaworld
from metaworld.env_dict import ALL_V3_ENVIRONMENTS
arrays = dict(np.load(sys.argv[1])); meta = json.loads(str(arrays["meta"]))
act = s.numpy_policy(arrays)
horizon = int(sys.argv[2]) if len(sys.argv) > 2 else 150
for i in range(4):
    fam, vec = arrays["goal_family"][i], arrays["goal_rand_vec"][i]
    env = ALL_V3_ENVIRONMENTS[fam]()
    size = len(env._random_reset_space.low)
    env.set_task(metaworld.Task(env_name=fam, data=pickle.dumps({"env_cls": ALL_V3_ENVIRONMENTS[fam], "rand_vec": np.asarray(vec[:size]), "partially_observable": True})))
    obs, _ = env.reset()
    z0 = obs[6]
    for t in range(horizon):
        a = np.clip(act(obs), -1, 1).astype(np.float32)
        obs, r, _, _, info = env.step(a)
        if t % 15 == 0 or t == horizon - 1:
            d = obs[4:7] - obs[0:3]
            print(f"goal {i} t {t:3d} hand {np.round(obs[0:3],3)} handle-hand {np.round(d,3)} lift {obs[6]-z0:+.3f} grip {obs[3]:.2f} a {np.round(a,2)} r {r:.2f} grasp {info['grasp_reward']:.2f} inplace {info['in_place_reward']:.2f}")
    print()
