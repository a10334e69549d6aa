#!/usr/bin/env bash
# The GPU benchmark batch, in priority order, inside one time budget (device machines cap a command
# at 10 minutes). Run from the repo root on the GPU machine:
#   OUT=/tmp/gpu BUDGET_S=560 bash benchmarks/gpu_run.sh [part]      part: 1 (default) or 2
# Wheels for Python 3.12 that the machine lacks (mujoco 4.0.1, mujoco-core, mujoco-mjx 3.17.0,
# trimesh) are installed from .whl/gpu312 when that folder exists; see RESULTS.md.
set -u
OUT=${OUT:-/tmp/gpu}
mkdir -p "$OUT"
if [ -d .whl/gpu312 ]; then
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site .whl/gpu312/*.whl || exit 1
  export PYTHONPATH=/tmp/site
fi
export PYTHONUNBUFFERED=1
deadline=$((SECONDS + ${BUDGET_S:-560}))
run() {  # runs "$@" with what is left of the budget, skipping it when under a minute is left
  local left=$((deadline - SECONDS))
  if [ "$left" -lt 60 ]; then echo "SKIPPED (budget): $*"; return; fi
  echo "+ $* (budget left ${left} s)"
  timeout "$left" "$@"
}
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
python3 -c "import jax, mujoco; print('jax', jax.__version__, jax.devices(), 'mujoco', mujoco.__version__)"
TASKS=$(python3 -c "import sys; sys.path.insert(0, '.'); import envs; print(','.join(envs.TASK_NAMES))" 2>/dev/null)
ET="python3 benchmarks/env_throughput.py --variants vmap --repeats 2 --timeout 400"
if [ "${1:-1}" = 1 ]; then
  run $ET --tasks mixed --batch-sizes 131072 --steps 50 --out "$OUT/gpu_mixed_131072.json"
  run python3 benchmarks/meta_iteration.py --size ml10 --families 5 --repeats 2 --out "$OUT/gpu_ml10.json"
  run $ET --tasks mixed --batch-sizes 8192,32768 --steps 50 --out "$OUT/gpu_mixed_sizes.json"
else
  run $ET --tasks "$TASKS" --batch-sizes 32768 --steps 50 --out "$OUT/gpu_tasks_32768.json"
  run python3 benchmarks/step_profile.py --task push-v3 --batch 32768 --out "$OUT/gpu_profile_push.json"
  run python3 benchmarks/meta_iteration.py --size default --repeats 2 --out "$OUT/gpu_default.json"
fi
