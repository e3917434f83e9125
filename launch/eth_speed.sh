#!/usr/bin/env bash
# Why ETH is the hard scene (issue #41): how fast each recording's people walk (astg-check-worlds
# --recordings), then the ETH-held-out ASTG (checkpoints/real/astg-loo-eth-s0) and the ORCA and straight
# baselines on ETH's 200 test worlds with the 20 people nearest the robot (as that run trained and was
# tested): as recorded; with the recording's time stretched twice (recording.seconds_per_frame=0.08: every
# person at half speed, over a recording twice as long, so other start moments); and ASTG as recorded with
# the lookahead reading the recording's next positions (--query-env: a perfect one-step prediction of the
# people). Into results/eth_speed/ (each astg-eval resumes its jobs after a kill).
#   bash launch/eth_speed.sh [OUT]   (default results/eth_speed; WORKERS=N, default the cores)
# The recordings: $ASTG_RL_ETH_UCY, else ../shared/data/eth_ucy beside the repository.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-results/eth_speed}
workers=${WORKERS:-$(nproc)}
if [ -z "${ASTG_RL_ETH_UCY:-}" ] && [ -d ../shared/data/eth_ucy ]; then
  export ASTG_RL_ETH_UCY="$(cd ../shared/data/eth_ucy && pwd)"
fi
[ -n "${ASTG_RL_ETH_UCY:-}" ] || { echo "ASTG_RL_ETH_UCY: not set (the folder of the ETH/UCY recordings)"; exit 2; }
run=checkpoints/real/astg-loo-eth-s0
common=(--scenarios ETH --episodes 200 --set recording.max_people=20 --workers "$workers" --no-progress --resume)
mkdir -p "$out"
start=$(date +%s)
set -x
.venv/bin/astg-check-worlds --recordings > "$out/recordings.md.tmp" && mv "$out/recordings.md.tmp" "$out/recordings.md"
.venv/bin/astg-eval "$run" --baselines orca straight "${common[@]}" --out "$out/recorded"
.venv/bin/astg-eval "$run" --baselines orca straight "${common[@]}" --set recording.seconds_per_frame=0.08 \
  --out "$out/half_speed"
.venv/bin/astg-eval "$run" --no-baselines --query-env "${common[@]}" --out "$out/query_env"
set +x
echo "written to $out/ in $(( $(date +%s) - start )) s"
