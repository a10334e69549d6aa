#!/usr/bin/env bash
# impl="warp" against impl="jax" on one GPU (GitHub issue 17 item 4; benchmarks/RESULTS.md §4 and §7),
# one device call, once warp-lang is staged (gpu_session.sh's header: the call carrying the last part,
# or any later call on the same warm machine):
#   OUT=$OUT bash benchmarks/warp_vs_jax_gpu.sh [single | mixed | union | union-step | trace | step-calls | graph-modes]
# single (the default): push-v3 env-step latency and throughput at 20 / 200 / 2 000 / 32 768 envs
#   under both impls, warp also without its overflow check ($MJX_MAML_WARP_OVERFLOW_CHECK=off: what the
#   check costs; envs/warp_physics.py), then the ML10-size meta-iteration of one family (reach-v3,
#   20 tasks x 10 episodes x 500 steps, twice) under both.
# mixed: the mixed-family cases under warp. The single mixed:ML10 program (`--variants vmap`: ten
#   families' warp steps in one XLA program) failed at its first run on 2026-12-23 with "Warp error:
#   unknown stream", before envs/warp_physics.py kept XLA's stream wrappers (`keep_external_streams`);
#   this runs it at 2 000 (latency) and 32 768 / 131 072 envs (throughput), one warp call per program
#   (`--variants per-family`) beside it, ML10's union scene against its families' own (union_scene_cost.py:
#   what a one-call union step would cost under Warp), and the ML10-size meta-iteration over ML10's ten families.
#   Measured on 2026-12-23 (tenth session, RESULTS.md §7): every case ran, the stream fix held.
# union: what the mixed case left open. ML10's union scene against its families under warp at the
#   meta-iteration's sizes (200 envs: ML10-size, 20 per family; 2 000), mixed:ML10 as one program at
#   524 288 envs, the trainer's default meta-iteration under both impls, and the ten-family ML10-size
#   iteration without the overflow check (what the check costs; until the twentieth session ten host
#   callbacks a step, now gated on the device).
# union-step: the union step itself (envs/union.py, `--mixed-step union`: one physics call per union
#   scene, ML10's two scene groups; `union-elliptic`: one, every family on the elliptic cone) against
#   the family-by-family step, under warp: the ten-family ML10-size meta-iteration the three ways, and
#   mixed:ML10 at 2 000 / 32 768 envs the three ways (a union step costs ~8.7x a family's per env at
#   8 192 envs, so larger batches belong to the family-by-family step and would not fit one call).
# trace: where the union iteration's env step spends its GPU time, kernel by kernel (step_trace.py: one
#   profiled run of 20 env steps; the kernels per step, their time, the GPU's idle share): ML10's two union
#   scenes at the ML10-size iteration's 200 envs, and one family (push-v3) at 200 and 2 000 envs.
# step-calls: one Warp call per env step ($MJX_MAML_WARP_STEP_CALLS=fused: FRAME_SKIP steps and the
#   kinematics pass in one FFI call, envs/warp_physics.py) against the default six: the ten-family
#   ML10-size iteration with the union step, and push-v3's env step at 20 / 200 / 2 000 / 32 768 envs.
# graph-modes: Warp's CUDA-graph modes ($MJX_MAML_WARP_GRAPH_MODE) on push-v3's fused step at 20 / 200 /
#   2 000 envs, then the union step's trace with the fused step. Measured in part on 2026-12-25 (RESULTS.md
#   §7, twenty-first session): "jax" fails (CUDA_ERROR_NOT_SUPPORTED), "warp-staged" is 12-26 % slower.
# Compiled first, timed one after another (gpu_session.sh WARM=1; the trace case compiles in its runs).
set -u
out=${OUT:?OUT must name the results folder}
warm=1
case "${1:-single}" in
  single)
    throughput="python3 benchmarks/env_throughput.py --tasks push-v3 --batch-sizes ${SIZES:-20,200,2000,32768} --variants vmap --steps 50 --repeats 2"
    iteration="python3 benchmarks/meta_iteration.py --size ml10 --families 1 --repeats 1 --skip-pieces"
    commands=(
      "$throughput --impl warp --out $out/push_warp.json"
      "$throughput --impl jax --out $out/push_jax.json"
      "MJX_MAML_WARP_OVERFLOW_CHECK=off $throughput --impl warp --out $out/push_warp_nocheck.json"
      "$iteration --impl warp --out $out/ml10size_reach_warp.json"
      "$iteration --impl jax --out $out/ml10size_reach_jax.json"
    ) ;;
  mixed)
    mixed="python3 benchmarks/env_throughput.py --tasks mixed:ML10 --steps 50 --repeats 2 --impl warp"
    iteration="python3 benchmarks/meta_iteration.py --size ml10 --families ML10 --repeats 1 --skip-pieces --impl warp"
    commands=(
      "$mixed --variants vmap --batch-sizes 2000,32768,131072 --out $out/mixed_ml10_warp_vmap.json"
      "$mixed --variants per-family --batch-sizes 32768,131072 --out $out/mixed_ml10_warp_per_family.json"
      "python3 benchmarks/union_scene_cost.py --families ML10 --impl warp --batch 8192 --steps 20 --repeats 2 --out $out/union_ml10_warp.json"
      "$iteration --out $out/ml10size_ml10_warp.json"
    ) ;;
  union)
    union="python3 benchmarks/union_scene_cost.py --families ML10 --impl warp --steps 20 --repeats 3"
    commands=(
      "$union --batch 200 --out $out/union_ml10_warp_200.json"
      "$union --batch 2000 --out $out/union_ml10_warp_2000.json"
      "python3 benchmarks/env_throughput.py --tasks mixed:ML10 --steps 50 --repeats 2 --impl warp --variants vmap --batch-sizes 524288 --out $out/mixed_ml10_warp_524k.json"
      "python3 benchmarks/meta_iteration.py --size default --repeats 2 --skip-pieces --impl warp --out $out/default_warp.json"
      "python3 benchmarks/meta_iteration.py --size default --repeats 2 --skip-pieces --impl jax --out $out/default_jax.json"
      "MJX_MAML_WARP_OVERFLOW_CHECK=off python3 benchmarks/meta_iteration.py --size ml10 --families ML10 --repeats 1 --skip-pieces --impl warp --out $out/ml10size_ml10_warp_nocheck.json"
    ) ;;
  union-step)
    iteration="python3 benchmarks/meta_iteration.py --size ml10 --families ML10 --repeats 2 --skip-pieces --impl warp"
    mixed="python3 benchmarks/env_throughput.py --tasks mixed:ML10 --steps 50 --repeats 2 --impl warp --batch-sizes 2000,32768"
    commands=(
      "$iteration --mixed-step union --out $out/ml10size_ml10_warp_union.json"
      "$iteration --mixed-step union-elliptic --out $out/ml10size_ml10_warp_union_elliptic.json"
      "$iteration --mixed-step per-family --out $out/ml10size_ml10_warp_per_family.json"
      "$mixed --variants union,union-elliptic --out $out/mixed_ml10_warp_union.json"
      "$mixed --variants vmap --out $out/mixed_ml10_warp_vmap.json"
    ) ;;
  trace)
    trace="python3 benchmarks/step_trace.py --steps 20 --impl warp"
    commands=(
      "$trace --tasks mixed:ML10 --batch 200 --mixed-step union --out $out/trace_ml10_union_200.json"
      "$trace --tasks push-v3 --batch 200 --out $out/trace_push_200.json"
      "$trace --tasks push-v3 --batch 2000 --out $out/trace_push_2000.json"
    )
    warm=0 ;;  # step_trace.py compiles, warms up and times in its own run
  step-calls)
    iteration="python3 benchmarks/meta_iteration.py --size ml10 --families ML10 --repeats 2 --skip-pieces --impl warp --mixed-step union"
    throughput="python3 benchmarks/env_throughput.py --tasks push-v3 --batch-sizes 20,200,2000,32768 --variants vmap --steps 50 --repeats 2 --impl warp"
    commands=(
      "MJX_MAML_WARP_STEP_CALLS=fused $iteration --out $out/union_fused.json"
      "MJX_MAML_WARP_STEP_CALLS=substeps $iteration --out $out/union_substeps.json"
      "MJX_MAML_WARP_STEP_CALLS=fused $throughput --out $out/push_fused.json"
      "MJX_MAML_WARP_STEP_CALLS=substeps $throughput --out $out/push_substeps.json"
    ) ;;
  graph-modes)
    throughput="MJX_MAML_WARP_STEP_CALLS=fused python3 benchmarks/env_throughput.py --tasks push-v3 --batch-sizes 20,200,2000 --variants vmap --steps 50 --repeats 2 --impl warp"
    commands=()
    for mode in warp jax warp-staged warp-staged-ex none; do
      commands+=("MJX_MAML_WARP_GRAPH_MODE=$mode $throughput --out $out/push_fused_graph_$mode.json")
    done
    commands+=("MJX_MAML_WARP_STEP_CALLS=fused python3 benchmarks/step_trace.py --steps 20 --impl warp --tasks mixed:ML10 --batch 200 --mixed-step union --out $out/trace_ml10_union_200_fused.json")
    warm=0 ;;
  *) echo "unknown case '$1'; allowed: single, mixed, union, union-step, trace, step-calls, graph-modes" >&2; exit 2 ;;
esac
WARM=$warm BUDGET_S=${BUDGET_S:-560} bash benchmarks/gpu_session.sh "${commands[@]}"
