#!/usr/bin/env bash
# The first 30 minutes of ASTG's full SPEC protocol (IL 3000 x 50 epochs, then RL with 100 updates per
# episode), validated every 50 RL episodes instead of 1000 so that its time-to-quality curve can be
# drawn beside the fast schedule's (issue #11; imitation alone takes about 20 of the 30 minutes here).
# Keeps the run's config.yaml, command.txt, log.csv and train.out in experiments/fast-sweep/full-protocol
# (no checkpoint: it only measures time to quality). Starts the measurement afresh each time.
#   bash launch/full_protocol_30min.sh [MINUTES]   (default 30)
set -euo pipefail
cd "$(dirname "$0")/.."
dir=experiments/fast-sweep/full-protocol
minutes=${1:-30}
rm -rf "$dir" && mkdir -p "$dir"
status=0
timeout "$((minutes * 60))" .venv/bin/astg-train model=astg seed=0 algorithm.val_every_episodes=50 \
  eval.episodes=0 progress=false run_dir="$dir" > "$dir/train.out" 2>&1 || status=$?
[ "$status" -eq 0 ] || [ "$status" -eq 124 ] || { echo "the run failed (exit $status): see $dir/train.out"; exit 1; }
rm -f "$dir/last.pt" "$dir/best.pt"
echo "written $dir (the first $minutes minutes)"
