"""Scratch (eighteenth session; sys.path names the checkout it ran from): Brax PPO on one family on the CPU, stochastic (brax's evaluator) and deterministic returns side by side."""
import functools, sys, time
sys.path.insert(0, "/work/main/benchmarks")
import envs
envs.runtime.configure()
import jax
import brax_ppo as B
from brax.training.agents.ppo import networks as ppo_networks, train as ppo
from mjx_maml.brax_adapter import BraxAdapter
name, steps, n_envs = sys.argv[1], int(float(sys.argv[2])), int(sys.argv[3])
extra = dict(a.split("=") for a in sys.argv[4:])
evaluate = B.success_evaluator(name, "jax", 16, 1000)
t0 = time.perf_counter()
def at_point(step, make_policy, params):
    rate, ret = evaluate(make_policy, params)
    print(f"{step:>10,d} deterministic: success {rate:.2f} return {ret:.1f} ({time.perf_counter()-t0:.0f} s)", flush=True)
def progress(step, m):
    print(f"{step:>10,d} brax eval (stochastic): return {float(m['eval/episode_reward']):.1f} success-steps {float(m.get('eval/episode_success', -1)):.1f}", flush=True)
settings = {**B.PLAYGROUND_PPO, "num_envs": n_envs, "batch_size": n_envs, "num_minibatches": 8}
settings.update({k: type(B.PLAYGROUND_PPO[k])(v) for k, v in extra.items() if k in B.PLAYGROUND_PPO})
scale = float(extra.get("reward_scaling", 0.1))
envs.runtime.install_brax_compat()
ppo.train(environment=BraxAdapter(name, goal_observable=True, impl="jax"), num_timesteps=steps, episode_length=500,
          num_evals=int(extra.get("evals", 5)), reward_scaling=scale, seed=0, num_eval_envs=16,
          network_factory=functools.partial(ppo_networks.make_ppo_networks, **B.PLAYGROUND_NETWORKS),
          run_evals=True, policy_params_fn=at_point, progress_fn=progress, **settings)
