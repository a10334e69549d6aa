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
#
# JOBS=N (for training runs, which leave the GPU mostly idle at these batch sizes; not with WARM=1): the commands run
# N at a time instead, each until the budget, without GPU preallocation, output in $OUT/job-<index>.log.
#
# MuJoCo Warp (`impl="warp"`) needs warp-lang, whose 149 MB wheel exceeds what one device call
# carries (64 MiB). Split it here, carry one part per call while the machine stays warm (30 s after
# each call), and the measuring call reassembles and installs it (RESULTS.md §4):
#   bash benchmarks/gpu_session.sh --split-warp /path/to/warp_lang-1.19.0-py3-none-manylinux_2_28_x86_64.whl [PART_BYTES]
#       -> .whl/warp/part-00 .. part-NN, .whl/warp/SHA256SUMS (the wheel's sha256) and .whl/warp/PARTS (the
#          parts' names). PART_BYTES defaults to what fits one call beside the working tree that travels
#          (64 MB less the tracked and untracked-not-ignored files, less a 2 MB margin; at most 40 MB):
#          27.7 MB, six parts, with the 34.3 MB tree of the twenty-third session. Split again when the tree has grown.
#   run(command="OUT=$OUT bash benchmarks/gpu_session.sh '<cmd>' ...", carry=[".whl/gpu312"])
#   run(command="bash benchmarks/gpu_session.sh --stage-warp", carry=[".whl/warp/part-00", ".whl/warp/SHA256SUMS", ".whl/warp/PARTS"])
#   ... the same for the other parts but the last ...
#   run(command="OUT=$OUT bash benchmarks/gpu_session.sh '<cmd>' ...", carry=[".whl/warp/part-NN", ".whl/warp/SHA256SUMS", ".whl/warp/PARTS"])
# Compile caches across machines (RESULTS.md §4): a fresh machine spends minutes compiling (the PAPER run's
# XLA compile 78 s and a first iteration of 109 s in which Warp builds its CUDA kernels). CACHES_OUT=1 packs
# the trainer's persistent XLA cache ($HOME/.cache/mjx_maml/jax) and Warp's kernel cache ($HOME/.cache/warp)
# into $OUT/gpu-caches.tgz at the end of the call (not past 16 MiB, what the device hands back per file);
# copy it to .whl/gpu-caches.tgz here and carry that with the next session's first call (beside .whl/gpu312),
# which unpacks it before anything runs. Not for measuring compile times: a restored cache makes them warm.
# Every call stages the parts it carries under /tmp/warp_parts (--stage-warp: and does nothing else),
# so the calls that stage parts can run commands too (the parts in any order); the call that brings
# the last part PARTS names reassembles and installs the wheel (a wrong sha256 is an error naming the
# staged parts). The working tree travels with every call (34.3 MB in the twenty-third session): no part fits one
# call's 64 MiB beside .whl/gpu312 (26 MB), so the wheels go first, alone.
set -u
CALL_MAX_BYTES=64000000   # what one device call carries, the working tree and the carried paths (64 MiB by
                          # the tool's README; a 26.7 MB tree and a 40 MB part were refused, so counted in MB)
CALL_MARGIN_BYTES=2000000 # room for the tree to grow between the split and the calls
WARP_PART_MAX_BYTES=40000000
tree_bytes() {  # the working tree that travels with a call: tracked and untracked-not-ignored files
  git ls-files -z --cached --others --exclude-standard | xargs -0 stat -c %s 2>/dev/null | awk '{n += $1} END {print n + 0}'
}
if [ "${1:-}" = --split-warp ]; then
  wheel=${2:?usage: --split-warp WHEEL [PART_BYTES]}
  part_bytes=${3:-$((CALL_MAX_BYTES - $(tree_bytes) - CALL_MARGIN_BYTES))}
  if ! [[ "$part_bytes" =~ ^[0-9]+$ ]] || [ "$part_bytes" -lt 1000000 ]; then
    echo "--split-warp: PART_BYTES must be a whole number of bytes, at least 1000000; got '$part_bytes' (the tree that travels is $(tree_bytes) bytes of the $CALL_MAX_BYTES a call carries)" >&2
    exit 2
  fi
  [ "$part_bytes" -gt "$WARP_PART_MAX_BYTES" ] && part_bytes=$WARP_PART_MAX_BYTES
  mkdir -p .whl/warp && rm -f .whl/warp/part-* || exit 1
  split -b "$part_bytes" -d -a 2 "$wheel" .whl/warp/part- || exit 1
  (cd "$(dirname "$wheel")" && sha256sum "$(basename "$wheel")") >.whl/warp/SHA256SUMS || exit 1
  (cd .whl/warp && ls part-*) >.whl/warp/PARTS || exit 1
  ls -l .whl/warp && exit 0
fi
stage_warp() {  # copies the carried parts into /tmp/warp_parts
  [ -d .whl/warp ] || return 0
  mkdir -p /tmp/warp_parts && cp .whl/warp/* /tmp/warp_parts/ && ls /tmp/warp_parts | tr '\n' ' ' && echo
}
install_warp() {  # reassembles and installs the staged wheel once every part that PARTS names is there
  [ -f /tmp/warp_parts/SHA256SUMS ] || return 0
  python3 -c "import warp" 2>/dev/null && return 0
  local missing
  missing=$(cd /tmp/warp_parts && for part in $(cat PARTS 2>/dev/null); do [ -f "$part" ] || printf '%s ' "$part"; done)
  if [ -n "$missing" ]; then echo "warp wheel: not installed yet, still to stage: $missing"; return 0; fi
  read -r sum name </tmp/warp_parts/SHA256SUMS
  mkdir -p /tmp/warp_wheel && cat /tmp/warp_parts/part-* >"/tmp/warp_wheel/$name"
  if [ "$(sha256sum "/tmp/warp_wheel/$name" | cut -d' ' -f1)" != "$sum" ]; then
    echo "warp wheel: sha256 mismatch for $name (staged parts: $(ls /tmp/warp_parts | tr '\n' ' ')); stage every part of .whl/warp" >&2
    return 1
  fi
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --target /tmp/site "/tmp/warp_wheel/$name" || return 1
  echo "installed $name (sha256 $sum)"
}
CACHE_DIRS=(.cache/mjx_maml/jax .cache/warp)  # under $HOME: the trainer's XLA cache, Warp's kernel cache
CACHES_CARRIED=.whl/gpu-caches.tgz
CACHES_MAX_BYTES=16777216  # the most the device hands back in one file
restore_caches() {  # unpacks a carried $CACHES_CARRIED into $HOME
  [ -f "$CACHES_CARRIED" ] || return 0
  mkdir -p "$HOME" && tar -xzf "$CACHES_CARRIED" -C "$HOME" || return 1
  echo "restored compile caches from $CACHES_CARRIED ($(du -sh "${CACHE_DIRS[@]/#/$HOME/}" 2>/dev/null | tr '\t\n' ' '))"
}
save_caches() {  # packs the caches of $CACHE_DIRS that exist into $OUT/gpu-caches.tgz (CACHES_OUT=1)
  local present=() dir bytes
  for dir in "${CACHE_DIRS[@]}"; do [ -d "$HOME/$dir" ] && present+=("$dir"); done
  if [ ${#present[@]} = 0 ]; then echo "CACHES_OUT=1: no compile cache under $HOME to pack"; return 0; fi
  tar -czf /tmp/gpu-caches.tgz -C "$HOME" "${present[@]}" || return 1
  bytes=$(stat -c %s /tmp/gpu-caches.tgz)
  if [ "$bytes" -gt "$CACHES_MAX_BYTES" ]; then
    echo "CACHES_OUT=1: not handed back: the caches pack to $bytes bytes, more than the $CACHES_MAX_BYTES the device returns per file ($(du -sh "${present[@]/#/$HOME/}" | tr '\t\n' ' '))"
    rm -f /tmp/gpu-caches.tgz
    return 0
  fi
  mv /tmp/gpu-caches.tgz "$OUT/gpu-caches.tgz" && echo "packed ${present[*]} into $OUT/gpu-caches.tgz ($bytes bytes)"
}
stage_warp || exit 1
if [ "${1:-}" = --stage-warp ]; then exit 0; fi
restore_caches || exit 1
if [ "${JOBS:-1}" -gt 1 ] && [ "${WARM:-0}" = 1 ]; then
  echo "WARM=1 times the commands one after another; it cannot be combined with JOBS=$JOBS" >&2
  exit 2
fi
OUT=${OUT:-/tmp/gpu}
mkdir -p "$OUT"
if [ -d .whl/gpu312 ] && ! python3 -c "import mujoco.mjx" 2>/dev/null; then
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site .whl/gpu312/*.whl || exit 1
fi
# the wheels, then the repository root (envs, mjx_maml: `python3 benchmarks/<script>.py` puts only benchmarks/ on the path)
export PYTHONPATH=/tmp/site:$PWD${PYTHONPATH:+:$PYTHONPATH}
install_warp || exit 1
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
  while [ "$(jobs -rp | wc -l)" -ge "${JOBS:-1}" ]; do wait -n; done
  i=$((i + 1))
  left=$((deadline - SECONDS))
  if [ "$left" -lt 60 ]; then echo "SKIPPED (budget): $cmd"; continue; fi
  if [ "${JOBS:-1}" -gt 1 ]; then
    echo "+ [job $((i - 1))] $cmd (budget left ${left} s, $(date +%T))"
    ( XLA_PYTHON_CLIENT_PREALLOCATE=false timeout "$left" bash -c "$cmd" >"$OUT/job-$((i - 1)).log" 2>&1
      echo "  [job $((i - 1))] exit $? at $SECONDS s" ) &
  else
    echo "+ $cmd (budget left ${left} s, $(date +%T))"
    timeout "$left" bash -c "$cmd"
  fi
done
wait
if [ "${CACHES_OUT:-0}" = 1 ]; then save_caches; fi
# The device tool hands back at most 8 files of $OUT (RESULTS.md §4): past that, everything under $OUT but
# the caches also goes into one archive, $OUT/out.tgz, which comes back in place of what is left out (unpack
# it with tar -xzf).
if [ "$(find "$OUT" -type f | wc -l)" -gt 8 ]; then
  tar -czf /tmp/gpu_session_out.tgz --exclude=./gpu-caches.tgz -C "$OUT" . && mv /tmp/gpu_session_out.tgz "$OUT/out.tgz" \
    && echo "packed $(find "$OUT" -type f ! -name out.tgz ! -name gpu-caches.tgz | wc -l) files of $OUT into $OUT/out.tgz (more than the 8 the device hands back)"
fi
