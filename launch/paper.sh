#!/usr/bin/env bash
# The paper's comparison: train ASTG, SARL, RGL and SG-DQN with the full SPEC protocol (seed 0), two runs
# at a time (one thread each, one per core), then evaluate them and the baselines on the suite with the
# published numbers alongside. Safe to rerun after a kill or at the start of a new session: finished
# runs are skipped, killed ones resume from last.pt (commit config.yaml, last.pt, best.pt and log.csv of
# each run folder to continue on another machine).
#   bash launch/paper.sh [RUNS_DIR]        (default runs/paper; DRY_RUN=1 prints the commands only;
#                                           PARALLEL=N runs N at a time, default 2)
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-runs/paper}
parallel=${PARALLEL:-2}
mkdir -p "$runs"
command_for() {  # the astg-train command of one model: skip, resume or start
  local model=$1 dir="$runs/$1-s0"
  if [ -f "$dir/summary.json" ]; then
    echo "echo $dir finished"
  elif [ -f "$dir/last.pt" ]; then
    echo ".venv/bin/astg-train resume=$dir"
  else
    echo ".venv/bin/astg-train model=$model seed=0 run_dir=$dir progress=false threads=1"
  fi
}
echo "training 4 runs, $parallel at a time (one thread each); each run's output in <run folder>/train.out"
for model in astg sarl rgl sgdqn; do
  cmd=$(command_for "$model")
  echo "+ $cmd"
  if [ -z "${DRY_RUN:-}" ] && [ "${cmd#echo}" = "$cmd" ]; then
    while [ "$(jobs -rp | wc -l)" -ge "$parallel" ]; do wait -n; done
    mkdir -p "$runs/$model-s0"
    bash -c "$cmd" >> "$runs/$model-s0/train.out" 2>&1 &
  fi
done
[ -n "${DRY_RUN:-}" ] || wait
eval_cmd=(.venv/bin/astg-eval "$runs/astg-s0" "$runs/sarl-s0" "$runs/rgl-s0" "$runs/sgdqn-s0" --published
          --out "$runs/eval" --no-progress)
echo "+ ${eval_cmd[*]}"
[ -n "${DRY_RUN:-}" ] || "${eval_cmd[@]}"
