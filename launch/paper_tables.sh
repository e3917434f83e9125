#!/usr/bin/env bash
# The paper-protocol results (issue #18) from checkpoints/paper, with no training: every run of
# launch/paper.sh trained to the end (summary.json) and the ORCA and straight baselines on the whole suite
# (the paper's nine scenarios and 20 dynamic humans (issue #42) x 1000 test episodes, the same worlds as launch/tables.sh's, the paper's rows
# alongside, seeds of a method folded into mean +- std), the learning curves of every paper run that has
# a log (finished or not: validation success, collision, timeout, t_weighted, return and loss against RL
# episodes), the training table (episodes, minutes, best and last validation, the run's own test), and
# the 5-human column of every finished run again with CrowdNav's query_env (its lookahead takes the humans'
# next states from the simulator: the issue's first known difference from the reference) in <out>/query_env;
# then, for checkpoints/paper into results/paper with 1000 episodes, the generated blocks of
# docs/results.md are refilled (launch/sync_readme.py). Resumable as launch/tables.sh is: finished
# (method, scenario) jobs are kept in <out>/jobs and <out>/query_env/jobs (tracked by git) and reused, so
# a rerun evaluates only the runs that finished since.
#   bash launch/paper_tables.sh [CHECKPOINTS_DIR] [OUT]   (defaults checkpoints/paper, results/paper;
#                                                          EPISODES=N for a shorter check, WORKERS=N)
set -euo pipefail
cd "$(dirname "$0")/.."
ck=${1:-checkpoints/paper}
out=${2:-results/paper}
episodes=${EPISODES:-1000}
workers=${WORKERS:-$(nproc)}
finished=() logged=() labels=()
for name in astg-s0 astg-s1 astg-s2 astg_spatial-s0 astg_temporal-s0 sarl-s0 sarl-s1 sarl-s2 rgl-s0 sgdqn-s0; do
  if [ -f "$ck/$name/summary.json" ]; then
    finished+=("$ck/$name") logged+=("$ck/$name") labels+=("$name")
  elif [ -f "$ck/$name/log.csv" ]; then
    echo "not in the tables: $ck/$name is not trained to the end (its curves are drawn)"
    logged+=("$ck/$name") labels+=("$name (in progress)")
  fi
done
[ ${#finished[@]} -gt 0 ] || { echo "paper_tables: no run of $ck is trained to the end (summary.json)"; exit 2; }
mkdir -p "$out"
start=$(date +%s)
set -x
.venv/bin/astg-eval "${finished[@]}" --baselines orca straight --published --episodes "$episodes" --scenarios paper 20 \
  --workers "$workers" --out "$out" --resume --no-progress
.venv/bin/astg-eval "${finished[@]}" --query-env --scenarios 5 --no-baselines --published --episodes "$episodes" \
  --workers "$workers" --out "$out/query_env" --resume --no-progress
.venv/bin/astg-progress "${logged[@]}" --labels "${labels[@]}" --curves "$out/learning_curves.png" \
  --write "$out/validations.md"
.venv/bin/astg-progress "${logged[@]}" --labels "${labels[@]}" --summary --write "$out/training.md"
if [ "$ck" = checkpoints/paper ] && [ "$out" = results/paper ] && [ "$episodes" = 1000 ]; then
  .venv/bin/python launch/sync_readme.py  # the generated blocks (<!-- from results/paper/... -->)
fi
set +x
echo "written to $out/ in $(( $(date +%s) - start )) s"
