#!/usr/bin/env bash
# GPU meta-training runs for GitHub issue 16's targets (benchmarks/RESULTS.md §11: reach-v3 with more data
# per iteration or Meta-SGD, a third push-v3 seed; not yet run on the device), several side by side on one
# GPU, each carried across 10-minute device calls by gpu_train_job.sh (train with --time-budget, resume,
# then meta-test on Meta-World's 50 test goals, K = 5). One device call:
#   OUT=$OUT bash benchmarks/maml_gpu_runs.sh
# with `runs/gpu` carried (what the last call handed back, unpacked from $OUT/runs-gpu.tgz with
# `tar -xzf ... -C runs`; absent the first time); the call ends by packing runs/gpu into $OUT again.
# Call it until every run holds eval/eval.json (a later call with a larger ITERATIONS trains on and
# evaluates again, keeping the earlier evaluation as eval-it<ITERATION>, gpu_train_job.sh). TRAIN_BUDGET_S (default 380) is each run's training
# time per call, BUDGET_S (default 540) the call's (gpu_session.sh); the rest is for meta-testing.
# CACHES_OUT=1 (gpu_session.sh) also hands back the XLA and Warp kernel caches for a fresh machine's first call.
# ONLY="NAME ..." runs just those (names of their run directories), all side by side (JOBS to limit).
# IMPL=warp (once warp-lang is staged, gpu_session.sh) runs the reach set under MuJoCo Warp instead, in
# runs/gpu-warp (packed into $OUT/runs-gpu-warp.tgz): the preset's control on seeds 0 and 1, a meta-batch
# of 40 tasks (ProMP's and pytorch-maml-rl's), a larger outer trust region, and the CPU's best arm (the
# KL-sized inner step 0.5 with std 0.37, §11) alone and with the meta-batch of 40; and the preset on
# ML1W:reach-v3 (examples/wide_goals.py: 1 000 training goals, ML1's test goals), seeds 0 and 1.
# The first six ran on 2026-12-23 (§11, tenth session); the ML1W pair ran on the CPU in the eleventh
# (§11: 66 / 84 / 82 % after one step on 3 seeds, no better than ML1's 50 goals) and is kept to repeat it under warp.
# SET=table2 (GitHub issue 18 items 2-3, RESULTS.md §10; needs warp-lang staged) runs PAPER and ML10 at the
# paper's scale instead, one after another (JOBS=1 unless set), in runs/gpu-table2 (packed into
# $OUT/runs-gpu-table2.tgz): TASKS_PER_FAMILY
# (default 10: 100 tasks in all, 1 M env steps per iteration in ~10 s on an H200, as 20 tasks take on an H100;
# the sixteenth to twentieth sessions' runs used 2) tasks per family x 10 episodes x 500 steps per phase,
# the default settings, `--impl warp --mixed-step union`,
# until ITERATIONS (default 1000) meta-iterations; PAPER then meta-tested as Table II (30 test variants per
# family, 5 fresh-data steps), ML10 with Meta-World's protocol. Set ITERATIONS to the count reached by the
# call before plus what fits, so that training ends inside the call and the meta-test follows in it
# (PAPER_ITERATIONS / ML10_ITERATIONS: one run's count, where the two runs stand at different iterations).
# paper and ml10 were started before the inner surrogate's clip became an option and resume with it (0.1);
# paper-unclipped is PAPER with today's default (`--inner-clip 0`, RESULTS.md §11 "The inner clip"):
# ONLY=paper-unclipped runs it alone. paper-cap is paper-unclipped with each inner step capped at KL INNER_MAX_KL
# (default 0.3, `--inner-max-kl`): unclipped, the inner step grew to KL 1.3 (6.6 at the worst task) by 95
# iterations and overshot sweep-into's 100 % before adaptation (RESULTS.md §10, twenty-fifth session).
# SET=table2-ppo (issue 18 item 2's PPO row) trains PPO from scratch for Table II beside the PAPER run's newest
# checkpoint: 500 updates of 10 x 500-step episodes on PPO_VARIANTS (default 10) of each test family's 30
# variants, in chunks of PPO_CHUNK (default 25) updates, stopping before BUDGET_S less 40 s and resuming in the
# next call (`python -m mjx_maml.evaluate ... --ppo.chunk --time-budget [--resume]`), into
# runs/gpu-table2/paper/eval-ppo; call it until that eval.json says "complete": true. It is SET=table2's
# ONLY=paper/eval-ppo (its --run-dir= keeps ONLY=paper to the training run). `SET=table2 ONLY="paper/eval-ppo
# paper-unclipped"` runs it beside a training run, but on one GPU the two take turns (RESULTS.md §10, twenty-fifth
# session: 326 s a PPO chunk instead of 124-134, 20 s a training iteration instead of 10.3), so SET=table2 runs the
# chosen runs one after another unless JOBS is set.
# runs/ is git-ignored: to resume in a later session, commit the handed-back $OUT/runs-gpu-table2.tgz as
# benchmarks/results/gpu_table2_run/runs-gpu-table2.tgz (RESULTS.md §10): a call that finds no runs/gpu-table2
# (a fresh machine or checkout) unpacks it first and resumes from its checkpoints.
set -u
train_budget=${TRAIN_BUDGET_S:-380}
impl=${IMPL:-jax}
job="bash benchmarks/gpu_train_job.sh"
test50() { echo "--variants 50 --adapt-steps 5 --report-steps 0 1 5 --no-baseline --impl $impl --seed $1"; }
reach="--task-set ML1:reach-v3 --preset large --iterations 45 --checkpoint-every 5 --impl $impl"
wide="--imports examples.wide_goals ${reach/ML1:reach-v3/ML1W:reach-v3}"  # ML1's test goals, 1 000 training goals
scale="--meta-batch-size ${TASKS_PER_FAMILY:-10} --episodes-per-task 10 --horizon 500 --checkpoint-every 5 --impl warp --mixed-step union"
push="--task-set ML1:push-v3 --meta-batch-size 20 --episodes-per-task 10 --iterations 80 --checkpoint-every 5 --impl $impl"
case "${SET:-$impl}" in
  table2|table2-ppo) root=gpu-table2
  ppo_dir=runs/gpu-table2/paper/eval-ppo ppo_budget=$((${BUDGET_S:-540} - 40))
  [ "$SET" = table2-ppo ] && ONLY=${ONLY:-paper/eval-ppo}
  runs=(
  "r=; [ -f $ppo_dir/eval.json ] && r=--resume; python3 -m mjx_maml.evaluate --run-dir=runs/gpu-table2/paper \
--out-dir $ppo_dir --variants 30 --adapt-steps 5 --impl warp --seed 0 --ppo.variants ${PPO_VARIANTS:-10} \
--ppo.chunk ${PPO_CHUNK:-25} --time-budget $ppo_budget \$r 2>&1 | tee -a runs/gpu-table2/paper/job.log"
  "$job runs/gpu-table2/paper $train_budget '--variants 30 --adapt-steps 5 --no-baseline --impl warp --seed 0' --task-set PAPER $scale --iterations ${PAPER_ITERATIONS:-${ITERATIONS:-1000}}"
  "$job runs/gpu-table2/ml10 $train_budget '--protocol metaworld --no-baseline --impl warp --seed 0' --task-set ML10 $scale --iterations ${ML10_ITERATIONS:-${ITERATIONS:-1000}}"
  "$job runs/gpu-table2/paper-unclipped $train_budget '--variants 30 --adapt-steps 5 --no-baseline --impl warp --seed 0' --task-set PAPER $scale --iterations ${PAPER_ITERATIONS:-${ITERATIONS:-1000}}"
  "$job runs/gpu-table2/paper-cap $train_budget '--variants 30 --adapt-steps 5 --no-baseline --impl warp --seed 0' --task-set PAPER $scale --inner-max-kl ${INNER_MAX_KL:-0.3} --iterations ${PAPER_ITERATIONS:-${ITERATIONS:-1000}}"
  ) ;;
  jax) root=gpu runs=(
  "$job runs/gpu/reach-mb40-e20 $train_budget '$(test50 0)' $reach --meta-batch-size 40"
  "$job runs/gpu/reach-mb20-e40 $train_budget '$(test50 0)' $reach --episodes-per-task 40"
  "$job runs/gpu/reach-mb20-e20-msgd $train_budget '$(test50 0)' $reach --learn-inner-lr"
  "$job runs/gpu/reach-mb40-e40 $train_budget '$(test50 0)' $reach --meta-batch-size 40 --episodes-per-task 40"
  "$job runs/gpu/reach-mb20-e20-kl03 $train_budget '$(test50 0)' $reach --inner-step kl --inner-kl-target 0.3"
  "$job runs/gpu/reach-mb20-e20-h256 $train_budget '$(test50 0)' $reach --hidden-sizes 256 256"
  "$job runs/gpu/reach-mb20-e20-kl05-std037-s1 $train_budget '$(test50 1)' $reach --inner-step kl --inner-kl-target 0.5 --init-log-std -1.0 --seed 1"
  "$job runs/gpu/push-mb20-e10-s2 $train_budget '$(test50 2)' $push --seed 2"
  ) ;;
  warp) root=gpu-warp runs=(
  "$job runs/gpu-warp/reach-mb20-e20 $train_budget '$(test50 0)' $reach"
  "$job runs/gpu-warp/reach-mb20-e20-s1 $train_budget '$(test50 1)' $reach --seed 1"
  "$job runs/gpu-warp/reach-mb40-e20 $train_budget '$(test50 0)' $reach --meta-batch-size 40"
  "$job runs/gpu-warp/reach-mb20-e20-okl03 $train_budget '$(test50 0)' $reach --outer-max-kl 0.03"
  "$job runs/gpu-warp/reach-mb20-e20-kl05-std037 $train_budget '$(test50 0)' $reach --inner-step kl --inner-kl-target 0.5 --init-log-std -1.0"
  "$job runs/gpu-warp/reach-mb40-e20-kl05-std037 $train_budget '$(test50 0)' $reach --meta-batch-size 40 --inner-step kl --inner-kl-target 0.5 --init-log-std -1.0"
  "$job runs/gpu-warp/reach-wide-mb20-e20 $train_budget '$(test50 0)' $wide"
  "$job runs/gpu-warp/reach-wide-mb20-e20-s1 $train_budget '$(test50 1)' $wide --seed 1"
  ) ;;
  *) echo "IMPL must be jax or warp (SET: table2, table2-ppo or unset); got IMPL='$impl' SET='${SET:-}'" >&2; exit 2 ;;
esac
if [ -n "${ONLY:-}" ]; then  # ONLY="reach-mb20-e40 ...": just these runs (their directory names)
  chosen=()
  for r in "${runs[@]}"; do for name in $ONLY; do [[ "$r" == *" runs/$root/$name "* ]] && chosen+=("$r"); done; done
  [ ${#chosen[@]} -gt 0 ] || { echo "ONLY=$ONLY names none of the runs" >&2; exit 2; }
  runs=("${chosen[@]}")
fi
landed="benchmarks/results/gpu_table2_run/runs-$root.tgz"  # the committed state of the table2 runs (RESULTS.md §10)
if [ "$root" = gpu-table2 ] && [ ! -d "runs/$root" ] && [ -f "$landed" ]; then
  mkdir -p runs && tar -xzf "$landed" -C runs && echo "resuming runs/$root from $landed"
fi
mkdir -p "runs/$root"
# the reach sets' small runs share the GPU well; the table2 runs each keep it busy, so they go one after another
[ "$root" = gpu-table2 ] && jobs_default=1 || jobs_default=${#runs[@]}
JOBS=${JOBS:-$jobs_default} BUDGET_S=${BUDGET_S:-540} bash benchmarks/gpu_session.sh "${runs[@]}"
status=$?
[ -n "${OUT:-}" ] && tar -czf "$OUT/runs-$root.tgz" -C runs "$root"
exit $status
