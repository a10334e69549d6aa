"""Seconds per MAML-PPO meta-iteration with the meta-batch split over N devices (RESULTS.md §8).

    python benchmarks/meta_iteration_devices.py --devices 1
    python benchmarks/meta_iteration_devices.py --devices 2     # N host CPU devices on a CPU machine

The trainer's default size (ML1 reach-v3, 10 tasks x 4 episodes x 150 steps, before and after
adaptation). Prints the compile time and three timed iterations.
"""

from __future__ import annotations

import argparse
import os
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--devices", type=int, default=1)
    parser.add_argument("--iterations", type=int, default=3)
    args = parser.parse_args()
    import envs
    import envs.task_sets

    envs.runtime.configure(cpu_devices=args.devices, compile_cache=None)  # before JAX starts
    import jax

    from mjx_maml.agents.maml import MAMLConfig, MAMLLearner
    from mjx_maml.sharding import device_mesh

    config = MAMLConfig(meta_batch_size=10, episodes_per_task=4, horizon=150)
    mesh = device_mesh(args.devices)
    env = envs.VectorEnv(("reach-v3",), config.meta_batch_size // args.devices * config.episodes_per_task)
    learner = MAMLLearner(config, env, envs.task_sets.ml1("reach-v3", 0), mesh)
    state = learner.init(jax.random.PRNGKey(0))
    start = time.perf_counter()
    meta_iteration = learner.meta_iteration.lower(state, state.rng).compile()
    print(f"{args.devices} device(s) ({jax.devices()[0].platform}): compile {time.perf_counter() - start:.1f} s")
    for i in range(args.iterations):
        start = time.perf_counter()
        state, metrics = meta_iteration(state, jax.random.PRNGKey(i))
        jax.block_until_ready(metrics)
        seconds = time.perf_counter() - start
        print(f"  iteration {i + 1}: {seconds:.2f} s, {learner.env_steps_per_iteration / seconds:.0f} env-steps/s")
    print(f"  load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
