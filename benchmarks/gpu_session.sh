#!/usr/bin/env bash
# One device-tool call's worth of GPU measurements (a command is capped at 10 minutes there):
#   OUT=/tmp/gpu BUDGET_S=560 bash benchmarks/gpu_session.sh "<cmd>" "<cmd>" ...
# Installs the Python 3.12 wheels of .whl/gpu312 (RESULTS.md §4), then runs each quoted command
# with what is left of the budget, skipping those for which under a minute is left.
set -u
OUT=${OUT:-/tmp/gpu}
mkdir -p "$OUT"
if [ -d .whl/gpu312 ]; then
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site .whl/gpu312/*.whl || exit 1
  export PYTHONPATH=/tmp/site
fi
export PYTHONUNBUFFERED=1 XLA_PYTHON_CLIENT_MEM_FRACTION=${XLA_PYTHON_CLIENT_MEM_FRACTION:-0.6}
deadline=$((SECONDS + ${BUDGET_S:-560}))
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
for cmd in "$@"; do
  left=$((deadline - SECONDS))
  if [ "$left" -lt 60 ]; then echo "SKIPPED (budget): $cmd"; continue; fi
  echo "+ $cmd (budget left ${left} s)"
  timeout "$left" bash -c "$cmd"
done
