#!/usr/bin/env bash
# One device-tool call's worth of GPU measurements (a command is capped at 10 minutes there):
#   OUT=/tmp/gpu BUDGET_S=560 [WARM=1] bash benchmarks/gpu_session.sh "<cmd>" "<cmd>" ...
# Installs the Python 3.12 wheels of .whl/gpu312 (RESULTS.md §4) where mujoco is missing, then runs
# each quoted command with what is left of the budget, skipping those for which under a minute is left.
#
# WARM=1 (for commands of benchmarks/env_throughput.py and meta_iteration.py): compiles first, then
# times. Each command is first run with `--compile-only` appended (JAX's persistent compilation cache
# in /tmp/jax_cache, no GPU preallocation; their output goes to $OUT/compile.log), MAX_COMPILES
# (default 3) side by side: XLA's GPU compiler uses several threads, and 7 compiles at once on the
# 16-core host (load 24-29) slowed each (push-v3 at 32 k envs: 35 s instead of 21-26 s). Then the commands
# run as given, one after another (each once its own compile is done), reading their programs from
# the cache: the timed runs never share the GPU, though they may share the host with later compiles.
set -u
OUT=${OUT:-/tmp/gpu}
mkdir -p "$OUT"
if [ -d .whl/gpu312 ] && ! python3 -c "import mujoco.mjx" 2>/dev/null; then
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site .whl/gpu312/*.whl || exit 1
  export PYTHONPATH=/tmp/site
fi
export PYTHONUNBUFFERED=1
deadline=$((SECONDS + ${BUDGET_S:-560}))
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader

compiled=/tmp/gpu_session_compiled
rm -rf "$compiled" && mkdir -p "$compiled"
if [ "${WARM:-0}" = 1 ]; then
  export JAX_COMPILATION_CACHE_DIR=/tmp/jax_cache
  compile_all() {  # compiles "$@" at most MAX_COMPILES at a time; $compiled/<index> marks each done
    local i=0
    for cmd in "$@"; do
      while [ "$(jobs -rp | wc -l)" -ge "${MAX_COMPILES:-3}" ]; do wait -n; done
      echo "+ [compile $i] $cmd --compile-only (at $SECONDS s)"
      ( XLA_PYTHON_CLIENT_PREALLOCATE=false timeout $((deadline - SECONDS)) bash -c "$cmd --compile-only" 2>&1 \
          | sed -u "s/^/[compile $i] /" >>"$OUT/compile.log"; touch "$compiled/$i" ) &
      i=$((i + 1))
    done
    wait
  }
  compile_all "$@" &
fi

export XLA_PYTHON_CLIENT_MEM_FRACTION=${XLA_PYTHON_CLIENT_MEM_FRACTION:-0.6}
i=0
for cmd in "$@"; do
  if [ "${WARM:-0}" = 1 ]; then
    while [ ! -e "$compiled/$i" ] && [ "$SECONDS" -lt "$deadline" ]; do sleep 1; done
    echo "  [compile $i] done at $SECONDS s"
  fi
  i=$((i + 1))
  left=$((deadline - SECONDS))
  if [ "$left" -lt 60 ]; then echo "SKIPPED (budget): $cmd"; continue; fi
  echo "+ $cmd (budget left ${left} s, $(date +%T))"
  timeout "$left" bash -c "$cmd"
done
