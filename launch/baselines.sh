#!/usr/bin/env bash
# The README's baseline table: ORCA robot and straight-to-goal, 1000 test episodes per scenario.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-results/baselines}
for env in circle_crossing train_mix row3and2 concave5; do
  .venv/bin/astg-eval --env "$env" --episodes 1000 --batch 100 --json "$out/$env.json"
  echo
done
