#!/usr/bin/env bash
# The first 30 minutes of ASTG's full SPEC protocol (IL 3000 x 50 epochs, then RL with 100 updates per
# episode), validated every 100 RL episodes instead of 1000 so that its time-to-quality curve can be
# drawn beside the fast schedule's (issue #11). Keeps the run's config.yaml, command.txt and log.csv in
# experiments/fast-sweep/full-protocol (no checkpoint: it only measures time to quality).
#   bash launch/full_protocol_30min.sh [MINUTES]   (default 30)
set -euo pipefail
cd "$(dirname "$0")/.."
dir=experiments/fast-sweep/full-protocol
minutes=${1:-30}
rm -rf "$dir.tmp"
timeout "$((minutes * 60))" .venv/bin/astg-train model=astg seed=0 algorithm.val_every_episodes=100 \
  eval.episodes=0 progress=false run_dir="$dir.tmp" > /dev/null 2>&1 || [ $? -eq 124 ]  # 124: time is up
rm -f "$dir.tmp/last.pt" "$dir.tmp/best.pt"
rm -rf "$dir" && mv "$dir.tmp" "$dir"
echo "written $dir (the first $minutes minutes)"
