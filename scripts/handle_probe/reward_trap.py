#!/usr/bin/env python3
"""What each learner's objective prefers on handle-pull-v3, in the REAL Meta-World: a learnt policy
against Meta-World's scripted expert (benchmarks/RESULTS.md §15, "Meta-World's reward prefers hovering").

For the first `--goals` goals of an export (`python -m mjx_maml.export`, a handle-pull-v3 run), plays
the export's mean action (goal as the export had it) and `SawyerHandlePullV3Policy` (goal
observable, as Meta-World's expert needs it) for 500 steps each in Meta-World 3.1.1, and prints the
mean of: the undiscounted return over the first 150 steps (the trainer's default episode) and over
all 500 (Meta-World's `max_path_length`), the discounted return at each `--gammas` over 150 and over
500 steps, and each episode's first success step (0: none). Runs in the venv of
scripts/record_metaworld_reference.py (Meta-World 3.1.1, MuJoCo 3.3.0)::

    /path/mwvenv/bin/python scripts/handle_probe/reward_trap.py runs/RUN/policy.npz [--goals 10] [--gammas 0.97 0.99 0.995]
"""

from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import score_in_metaworld  # (scripts/: the export's NumPy policy and the episode player)

FAMILY = "handle-pull-v3"
HORIZONS = (150, 500)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("policy", help=f"an export of a {FAMILY} run (python -m mjx_maml.export)")
    parser.add_argument("--goals", type=int, default=10, help="the export's first goals to play (default 10)")
    parser.add_argument("--gammas", type=float, nargs="+", default=[0.97, 0.99, 0.995], help="discounts to report")
    args = parser.parse_args(argv)
    arrays = dict(np.load(args.policy))
    families = arrays["goal_family"].tolist()
    if set(families) != {FAMILY}:
        raise SystemExit(f"reward_trap: error: {args.policy} holds goals of {sorted(set(families))}; it must hold {FAMILY} only")
    if not 1 <= args.goals <= len(families):
        raise SystemExit(f"reward_trap: error: --goals must be in 1..{len(families)}; got {args.goals}")
    if not all(0 < g <= 1 for g in args.gammas):
        raise SystemExit(f"reward_trap: error: --gammas must lie in (0, 1]; got {args.gammas}")

    import metaworld
    from metaworld.env_dict import ALL_V3_ENVIRONMENTS
    from metaworld.policies import SawyerHandlePullV3Policy

    cls = ALL_V3_ENVIRONMENTS[FAMILY]
    env = cls()
    players = {"learnt (mean action)": (score_in_metaworld.numpy_policy(arrays), None),
               "Meta-World's expert": (SawyerHandlePullV3Policy().get_action, True)}
    for label, (act, observable) in players.items():
        rows = []
        for i in range(args.goals):
            shown = bool(arrays["goal_observable"][i]) if observable is None else observable
            data = {"env_cls": cls, "rand_vec": np.asarray(arrays["goal_rand_vec"][i][:3], np.float64), "partially_observable": not shown}
            env.set_task(metaworld.Task(env_name=FAMILY, data=pickle.dumps(data)))
            _, _, rewards, _, _, first = score_in_metaworld.play(env, lambda: env.reset()[0], act, max(HORIZONS))
            rewards = rewards.astype(np.float64)
            rows.append([*(rewards[:h].sum() for h in HORIZONS),
                         *(np.sum(rewards[:h] * g ** np.arange(h)) for g in args.gammas for h in HORIZONS), first])
        rows = np.asarray(rows)
        columns = [f"return@{h}" for h in HORIZONS] + [f"disc{g}@{h}" for g in args.gammas for h in HORIZONS]
        print(f"{label}: " + "  ".join(f"{c} {v:.1f}" for c, v in zip(columns, rows[:, :-1].mean(0)))
              + f"  first success {rows[:, -1].astype(int).tolist()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
