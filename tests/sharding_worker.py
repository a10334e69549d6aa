"""Runs one MAML meta-iteration on the point mass over a device mesh and prints the result as JSON.

Used by tests/test_sharding.py in fresh processes (XLA's host device count and jax.distributed must
be configured before JAX starts):

    python -m tests.sharding_worker --devices N [--cpu-devices N]
    python -m tests.sharding_worker --coordinator 127.0.0.1:PORT --num-processes 2 --process-id I
"""

from __future__ import annotations

import argparse
import json


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--devices", type=int, default=0, help="mesh size (0: all devices)")
    parser.add_argument("--cpu-devices", type=int, default=1)
    parser.add_argument("--coordinator", default="")
    parser.add_argument("--num-processes", type=int, default=1)
    parser.add_argument("--process-id", type=int, default=0)
    parser.add_argument("--task-set", default="test:pointmass2")
    parser.add_argument("--settings", choices=("paper", "default"), default="paper",
                        help="MAML-PPO's settings: the paper's (Adam outer step) or the default (TRPO outer step)")
    args = parser.parse_args()
    import envs.runtime

    envs.runtime.configure(cpu_devices=args.cpu_devices)  # before JAX starts
    import jax
    import numpy as np

    if args.num_processes > 1:
        jax.distributed.initialize(args.coordinator, args.num_processes, args.process_id)

    import envs.task_sets
    from mjx_maml.agents.maml import MAMLConfig, MAMLLearner
    from mjx_maml.agents.maml_config import PAPER_SETTINGS
    from mjx_maml.sharding import device_mesh
    from tests import pointmass

    settings = PAPER_SETTINGS if args.settings == "paper" else {}
    config = MAMLConfig(**{**settings, "meta_batch_size": 4, "episodes_per_task": 2, "horizon": 12, "hidden_sizes": (16,)})
    mesh = device_mesh(args.devices or None)
    n_devices = mesh.devices.size
    task_set = envs.task_sets.get(args.task_set, 0)
    families = task_set.train_families
    seen_batches = []

    class RecordingEnv(pointmass.PointMassVectorEnv):
        def reset(self, rng, tasks):
            seen_batches.append(int(tasks.rand_vec.shape[0]))
            return super().reset(rng, tasks)

    env = RecordingEnv(families, config.meta_batch_size // n_devices * config.episodes_per_task)
    learner = MAMLLearner(config, env, task_set, mesh)
    state = learner.init(jax.random.PRNGKey(0))
    state, metrics = learner.meta_iteration(state, jax.random.PRNGKey(1))
    params = jax.tree.leaves(state.params)
    local = [np.asarray(p.addressable_shards[0].data) for p in params]
    print(
        json.dumps(
            {
                "n_devices": n_devices,
                "process_count": jax.process_count(),
                "device_batch": seen_batches[0],
                "params_sharding_devices": len(params[0].sharding.device_set),
                "params_fully_replicated": all(p.sharding.is_fully_replicated for p in params),
                "params": [p.ravel().tolist() for p in local],
                "post_return": float(np.asarray(metrics["post_return"].addressable_shards[0].data)),
            }
        )
    )


if __name__ == "__main__":
    main()
