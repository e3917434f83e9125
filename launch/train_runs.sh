#!/usr/bin/env bash
# Trains a set of run folders named <model>-s<seed> on one schedule, two at a time (one thread each, one
# per core): launch/fast.sh (the shipped fast-schedule policies) and launch/paper.sh (the paper's
# protocol) call it. The schedule is "fast" (experiment=fast: each method's SPEC schedule scaled the same
# way, configs/algorithm/*_fast.yaml) or "paper" (each method's SPEC schedule as it is). Safe to rerun
# after a kill or in a new session on a fresh clone: finished runs (summary.json) are skipped, killed
# ones resume from their compact last.pt (a folder started on another schedule than today's is refused),
# and last.pt is removed once a run has finished (a shipped folder keeps best.pt, config.yaml,
# command.txt, log.csv, summary.json, train.out and, for newer runs, provenance.log). Exits 1 and names
# the runs that failed, if any.
#   bash launch/train_runs.sh fast|paper OUT_DIR   (DRY_RUN=1 prints the commands only; PARALLEL=N runs N
#                                                  at a time, default 2; ONLY="astg-s0 sarl-s0" trains just
#                                                  those)
set -euo pipefail
cd "$(dirname "$0")/.."
schedule=${1:-}
out=${2:-}
case "$schedule" in
  fast) experiment=(experiment=fast) ;;
  paper) experiment=() ;;
  *) echo "schedule: must be fast or paper, got '$schedule'"; exit 2 ;;
esac
[ -n "$out" ] || { echo "OUT_DIR: missing (the folder of the run folders)"; exit 2; }
parallel=${PARALLEL:-2}
runs=(astg-s0 sarl-s0 astg_spatial-s0 astg_temporal-s0 rgl-s0 sgdqn-s0 astg-s1 sarl-s1 astg-s2 sarl-s2)
[ -z "${ONLY:-}" ] || read -r -a runs <<< "$ONLY"
[[ "$parallel" =~ ^[1-9][0-9]*$ ]] || { echo "PARALLEL: must be a whole number >= 1, got '$parallel'"; exit 2; }
(( BASH_VERSINFO[0] > 4 || (BASH_VERSINFO[0] == 4 && BASH_VERSINFO[1] >= 3) )) || { echo "needs bash >= 4.3"; exit 2; }
for name in "${runs[@]}"; do
  [[ "$name" =~ ^[a-z_]+-s[0-9]+$ ]] || { echo "run '$name': names are <model>-s<seed>, e.g. astg-s0"; exit 2; }
done
mkdir -p "$out"
statuses=$(mktemp -d)
same_schedule() {  # whether a started folder's algorithm section is today's schedule for its model
  .venv/bin/python - "$1" "$2" "${experiment[@]}" <<'PY'
import sys
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from astg_rl.config import CONFIG_DIR
folder, model, *experiment = sys.argv[1:]
with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
    today = OmegaConf.to_container(compose("train", overrides=[*experiment, f"model={model}"]).algorithm)
sys.exit(0 if OmegaConf.to_container(OmegaConf.load(f"{folder}/config.yaml"))["algorithm"] == today else 1)
PY
}
command_for() {  # the astg-train command of one run folder name (<model>-s<seed>): skip, resume or start
  local name=$1 dir="$out/$1" model=${1%-s*} seed=${1##*-s}
  if [ -f "$dir/summary.json" ]; then
    echo "echo $dir finished"
  elif [ -f "$dir/config.yaml" ]; then  # started: continue from last.pt (or from the start if none yet)
    if same_schedule "$dir" "$model"; then
      echo ".venv/bin/astg-train resume=$dir"
    else
      echo "echo $dir was started on another schedule than today's $schedule schedule: move it away to start afresh"
    fi
  else
    echo ".venv/bin/astg-train ${experiment[*]:+${experiment[*]} }model=$model seed=$seed run_dir=$dir progress=false"
  fi
}
run_one() {  # trains one run, then drops its resumable state (the folder is what ships)
  local name=$1 cmd=$2 dir="$out/$1" code=0
  bash -c "$cmd" >> "$dir/train.out" 2>&1 || code=$?
  [ "$code" -ne 0 ] || [ ! -f "$dir/summary.json" ] || rm -f "$dir/last.pt"
  echo "$code" > "$statuses/$name"
}
echo "training ${#runs[@]} runs on the $schedule schedule into $out/, $parallel at a time (one thread each); output in <run>/train.out"
for name in "${runs[@]}"; do
  if [ -z "${DRY_RUN:-}" ]; then
    while [ "$(jobs -rp | wc -l)" -ge "$parallel" ]; do wait -n || true; done
  fi
  cmd=$(command_for "$name")
  echo "+ $cmd"
  if [ -z "${DRY_RUN:-}" ] && [ "${cmd#echo}" = "$cmd" ]; then
    mkdir -p "$out/$name"
    run_one "$name" "$cmd" &
  fi
done
[ -n "${DRY_RUN:-}" ] || wait
failed=()
for name in "${runs[@]}"; do
  if [ -f "$statuses/$name" ] && [ "$(cat "$statuses/$name")" != 0 ]; then failed+=("$name"); fi
done
rm -rf "$statuses"
if [ "${#failed[@]}" -gt 0 ]; then echo "failed: ${failed[*]} (see $out/<run>/train.out)"; exit 1; fi
