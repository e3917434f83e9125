#!/usr/bin/env bash
# The shipped policies (issue #11): ASTG, ASTG spatial-only, ASTG temporal-only, SARL, RGL and SG-DQN on
# the fast schedule (experiment=fast: each method's SPEC schedule scaled the same way, configs/algorithm/
# *_fast.yaml), seed 0, plus seeds 1 and 2 for ASTG and SARL: ten runs into checkpoints/<model>-s<seed>/,
# two at a time (one thread each, one per core). Safe to rerun after a kill or in a new session on a
# fresh clone: finished runs (summary.json) are skipped, killed ones resume from their compact last.pt,
# which is removed once a run has finished (a shipped folder keeps best.pt, config.yaml, command.txt,
# log.csv, summary.json and train.out).
#   bash launch/fast.sh [CHECKPOINTS_DIR]   (default checkpoints; DRY_RUN=1 prints the commands only;
#                                            PARALLEL=N runs N at a time, default 2; ONLY="astg-s0 sarl-s0"
#                                            trains just those)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-checkpoints}
parallel=${PARALLEL:-2}
runs=(astg-s0 sarl-s0 astg_spatial-s0 astg_temporal-s0 rgl-s0 sgdqn-s0 astg-s1 sarl-s1 astg-s2 sarl-s2)
[ -z "${ONLY:-}" ] || read -r -a runs <<< "$ONLY"
mkdir -p "$out"
command_for() {  # the astg-train command of one run folder name (<model>-s<seed>): skip, resume or start
  local name=$1 dir="$out/$1" model=${1%-s*} seed=${1##*-s}
  if [ -f "$dir/summary.json" ]; then
    echo "echo $dir finished"
  elif [ -f "$dir/config.yaml" ]; then  # started: continue from last.pt (or from the start if none yet)
    echo ".venv/bin/astg-train resume=$dir"
  else
    echo ".venv/bin/astg-train experiment=fast model=$model seed=$seed run_dir=$dir progress=false"
  fi
}
run_one() {  # trains one run, then drops its resumable state (the folder is what ships)
  local dir=$1 cmd=$2
  bash -c "$cmd" >> "$dir/train.out" 2>&1 && { [ ! -f "$dir/summary.json" ] || rm -f "$dir/last.pt"; }
}
echo "training ${#runs[@]} runs into $out/, $parallel at a time (one thread each); output in <run>/train.out"
for name in "${runs[@]}"; do
  cmd=$(command_for "$name")
  echo "+ $cmd"
  if [ -z "${DRY_RUN:-}" ] && [ "${cmd#echo}" = "$cmd" ]; then
    while [ "$(jobs -rp | wc -l)" -ge "$parallel" ]; do wait -n || true; done
    mkdir -p "$out/$name"
    run_one "$out/$name" "$cmd" &
  fi
done
[ -n "${DRY_RUN:-}" ] || wait
