"""Meta-World's scripted expert in a scene of ours: its success rate on sampled variants of one family.

The fidelity check behind the union step's cone choice (GitHub issue 17, benchmarks/RESULTS.md §7):
a family is stepped in its own scene (`--scene own`), in a union scene of itself alone on its own cone
(`union`), or on the elliptic cone (`union-elliptic`: what `--mixed-step union-elliptic` gives it), and
Meta-World's expert (`envs.experts`, goal observable) runs one episode on each of `--variants`
variants. The tests check 20 variants against a 90 % floor (tests/test_fidelity.py, tests/test_union.py);
this takes more, for an interval. Needs `metaworld` (the test extra); CPU or GPU.

    python benchmarks/expert_rate.py --family peg-insert-side-v3 --scene own --variants 50
    python benchmarks/expert_rate.py --family peg-insert-side-v3 --scene union-elliptic --variants 50 --out peg.json
"""

from __future__ import annotations

import argparse
import json
import time

import common  # noqa: F401  (XLA's CPU flags before JAX starts)
import envs
from envs import experts, union
from mjx_maml.stats import wilson_interval

SCENES = {"own": None, "union": None, "union-elliptic": "elliptic"}  # scene -> the union's cone (own: no union)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--family", required=True, choices=sorted(experts.SCRIPTED_POLICIES))
    parser.add_argument("--scene", default="own", choices=list(SCENES))
    parser.add_argument("--variants", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0, help="variants sampled with PRNGKey(seed), reset with seed + 1")
    parser.add_argument("--out", default=None, help="JSON file for the result")
    args = parser.parse_args(argv)
    if args.variants < 1:
        parser.error(f"--variants must be >= 1; got {args.variants}")
    env = envs.make(args.family) if args.scene == "own" else union.UnionEnv((args.family,), cone=SCENES[args.scene])
    start = time.perf_counter()
    succeeded = experts.expert_success(env, args.family, args.variants, args.seed)
    low, high = wilson_interval(int(succeeded.sum()), args.variants)
    result = {"machine": common.machine_info(), "family": args.family, "scene": args.scene, "variants": args.variants,
              "seed": args.seed, "success_rate": float(succeeded.mean()), "wilson_95": [low, high],
              "failed_variants": [int(i) for i in (~succeeded).nonzero()[0]], "wall_s": time.perf_counter() - start}
    print(f"{args.family} in {args.scene}: expert success {succeeded.mean():.0%} [{low:.0%}, {high:.0%}] of "
          f"{args.variants} variants ({result['wall_s']:.0f} s)")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(result, f, indent=1)
    return result


if __name__ == "__main__":
    main()
