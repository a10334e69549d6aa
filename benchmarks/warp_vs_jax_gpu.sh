#!/usr/bin/env bash
# impl="warp" against impl="jax" on one GPU (GitHub issue 17 item 4; benchmarks/RESULTS.md §4), one
# device call, once warp-lang is staged (gpu_session.sh's header: the call carrying the last part):
#   OUT=$OUT bash benchmarks/warp_vs_jax_gpu.sh
# push-v3 env-step latency and throughput at 20 / 200 / 2 000 / 32 768 envs under both impls, warp
# also without its per-step overflow check ($MJX_MAML_WARP_OVERFLOW_CHECK=off: what the check's host
# callback costs), then the ML10-size meta-iteration of one family (reach-v3, 20 tasks x 10 episodes x
# 500 steps, twice) under both. Compiled first, timed one after another (gpu_session.sh WARM=1).
set -u
out=${OUT:?OUT must name the results folder}
sizes=${SIZES:-20,200,2000,32768}
throughput="python3 benchmarks/env_throughput.py --tasks push-v3 --batch-sizes $sizes --variants vmap --steps 50 --repeats 2"
iteration="python3 benchmarks/meta_iteration.py --size ml10 --families 1 --repeats 1 --skip-pieces"
WARM=1 BUDGET_S=${BUDGET_S:-560} bash benchmarks/gpu_session.sh \
  "$throughput --impl warp --out $out/push_warp.json" \
  "$throughput --impl jax --out $out/push_jax.json" \
  "MJX_MAML_WARP_OVERFLOW_CHECK=off $throughput --impl warp --out $out/push_warp_nocheck.json" \
  "$iteration --impl warp --out $out/ml10size_reach_warp.json" \
  "$iteration --impl jax --out $out/ml10size_reach_jax.json"
