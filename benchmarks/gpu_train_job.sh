#!/usr/bin/env bash
# One meta-training run carried across capped device calls, then meta-tested (GitHub issue 18 item 1):
#   bash benchmarks/gpu_train_job.sh RUN_DIR TRAIN_BUDGET_S "EVALUATE_OPTIONS" TRAIN_OPTIONS...
# Trains RUN_DIR for at most TRAIN_BUDGET_S seconds (`--time-budget`; `--resume` where RUN_DIR already
# holds a run), and once training is done runs `python -m mjx_maml.evaluate --run-dir RUN_DIR
# EVALUATE_OPTIONS` (outputs in RUN_DIR/eval). A run whose eval/eval.json already scores its newest
# checkpoint is not evaluated again, or, where that evaluation stopped at its --time-budget ("complete":
# false, a chunked PPO baseline), is continued with --resume; one that scores an older checkpoint (the
# run trained on since, with a larger --iterations) is kept as eval-it<ITERATION> and the newest evaluated.
# Call it again in the next device call with the same arguments (and RUN_DIR carried back) to go on. The output of every call is
# appended to RUN_DIR/job.log. One command of gpu_session.sh each, e.g. (JOBS=4: four runs side by side):
#   OUT=$OUT JOBS=4 BUDGET_S=520 bash benchmarks/gpu_session.sh \
#     "bash benchmarks/gpu_train_job.sh runs/gpu/reach 380 '--variants 50 --adapt-steps 5 --report-steps 0 1 5 --no-baseline' --task-set ML1:reach-v3 --preset large" ...
set -u
if [ $# -lt 3 ]; then echo "usage: $0 RUN_DIR TRAIN_BUDGET_S \"EVALUATE_OPTIONS\" TRAIN_OPTIONS..." >&2; exit 2; fi
run=$1 budget=$2 evaluate_options=$3
shift 3
mkdir -p "$run"
resume=
[ -f "$run/config.json" ] && resume=--resume
set -o pipefail
log=$(mktemp)
python3 -m mjx_maml.train --out-dir "$run" --time-budget "$budget" $resume "$@" 2>&1 | tee "$log"
status=$?
cat "$log" >>"$run/job.log"
trained=$(grep -c '^done:\|^nothing to do:' "$log")
rm -f "$log"
[ "$status" = 0 ] || exit "$status"
[ "$trained" -gt 0 ] || exit 0  # stopped at the time budget: the next call resumes
newest=$(ls "$run/checkpoints" | grep -x '[0-9]*' | sort -n | tail -1)
resume=
if [ -f "$run/eval/eval.json" ]; then
  read -r scored complete < <(python3 -c 'import json, sys; e = json.load(open(sys.argv[1])); print(e["run"]["iteration"], e["complete"])' \
    "$run/eval/eval.json") || exit 1
  if [ "$scored" = "$newest" ] && [ "$complete" = True ]; then
    echo "$run: checkpoint $newest evaluated already ($run/eval/eval.json)"; exit 0
  elif [ "$scored" = "$newest" ]; then
    resume=--resume && echo "$run: continuing the evaluation of checkpoint $newest that stopped at its time budget"
  else
    mv "$run/eval" "$run/eval-it$scored" && echo "$run: kept the evaluation of checkpoint $scored as $run/eval-it$scored"
  fi
fi
# shellcheck disable=SC2086  # the options are one quoted word of several
python3 -m mjx_maml.evaluate --run-dir "$run" $evaluate_options $resume 2>&1 | tee -a "$run/job.log"
