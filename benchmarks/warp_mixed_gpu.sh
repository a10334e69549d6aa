#!/usr/bin/env bash
# The mixed-family measurements of impl="warp" on one GPU (GitHub issue 17 item 4; benchmarks/RESULTS.md
# §7, "MuJoCo Warp against MJX's JAX impl"), one device call once warp-lang is staged (gpu_session.sh's
# header: the call carrying the last part, or any later call on the same warm machine):
#   OUT=$OUT bash benchmarks/warp_mixed_gpu.sh
# The single mixed:ML10 program (`--variants vmap`: ten families' warp steps in one XLA program)
# failed at its first run on 2026-12-23 with "Warp error: unknown stream" (MuJoCo Warp's FFI callback
# could not find XLA's stream in Warp's stream registry). This call separates the cases: one warp call
# per program (`--variants per-family`, ten programs in turn), the single program at a small batch as
# it failed, the same with XLA's command buffers off, and the ML10-size meta-iteration over ML10's
# ten families (ten warp calls per step in one program), compiled first and timed one after another.
set -u
out=${OUT:?OUT must name the results folder}
mixed="python3 benchmarks/env_throughput.py --tasks mixed:ML10 --steps 50 --repeats 2 --impl warp"
iteration="python3 benchmarks/meta_iteration.py --size ml10 --families ML10 --repeats 1 --skip-pieces --impl warp"
WARM=1 BUDGET_S=${BUDGET_S:-560} bash benchmarks/gpu_session.sh \
  "$mixed --variants per-family --batch-sizes 32768,131072 --out $out/mixed_ml10_warp_per_family.json" \
  "$mixed --variants vmap --batch-sizes 2000 --out $out/mixed_ml10_warp_vmap_2000.json" \
  "XLA_FLAGS=--xla_gpu_enable_command_buffer= $mixed --variants vmap --batch-sizes 2000 --out $out/mixed_ml10_warp_vmap_2000_nocmdbuf.json" \
  "$iteration --out $out/ml10size_ml10_warp.json"
