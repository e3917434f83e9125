#!/usr/bin/env bash
# The paper's comparison: train ASTG, SARL, RGL and SG-DQN with the full SPEC protocol (seed 0), then
# evaluate them and the baselines on the suite with the published numbers alongside. Safe to rerun after
# a kill or at the start of a new session: finished runs are skipped, killed ones resume from last.pt.
#   bash launch/paper.sh [RUNS_DIR]        (default runs/paper; DRY_RUN=1 prints the commands only)
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-runs/paper}
run() { echo "+ $*"; [ -n "${DRY_RUN:-}" ] || "$@"; }
for model in astg sarl rgl sgdqn; do
  dir="$runs/$model-s0"
  if [ -f "$dir/summary.json" ]; then
    echo "$dir: finished"
  elif [ -f "$dir/last.pt" ]; then
    run .venv/bin/astg-train "resume=$dir"
  else
    run .venv/bin/astg-train "model=$model" seed=0 "run_dir=$dir" progress=false
  fi
done
run .venv/bin/astg-eval "$runs/astg-s0" "$runs/sarl-s0" "$runs/rgl-s0" "$runs/sgdqn-s0" --published \
  --out "$runs/eval" --no-progress
