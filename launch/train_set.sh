#!/usr/bin/env bash
# The ten runs of a comparison, as two Hydra sweeps of astg-train (issue #21): ASTG, ASTG spatial-only,
# ASTG temporal-only, SARL, RGL and SG-DQN at seed 0, then seeds 1 and 2 of ASTG and SARL, into
# OUT_DIR/<model>-s<seed>/, on the "fast" schedule (experiment=fast: each method's SPEC schedule scaled the
# same way) or the "paper" one (each method's SPEC schedule as it is). launch/fast.sh and launch/paper.sh
# call it. What a job does with its folder is astg-train's (src/astg_rl/cli/train.py), on any launcher:
# a finished run (summary.json) has nothing to do, a killed one resumes exactly from its compact last.pt,
# a folder of another config is refused in one line; a run that finishes drops last.pt (keep_last=false),
# and the job's output is appended to <run>/train.out. A sweep names its failed jobs and exits 2; its
# other jobs go on, and so does the second sweep.
#   bash launch/train_set.sh fast|paper OUT_DIR [OVERRIDE...]
#     Two runs at a time on this machine (hydra/launcher=two_at_a_time: joblib, one thread each). Every
#     override goes to both sweeps: hydra/launcher=slurm hydra.launcher.partition=cpu (docs/cluster.md),
#     hydra/launcher=ray, model=astg (that model only), ... DRY_RUN=1: each job only says what it would
#     do (astg-train --dry-run).
set -uo pipefail
cd "$(dirname "$0")/.."
source launch/stoppable.sh
schedule=${1:-}
out=${2:-}
case "$schedule" in
  fast) experiment=(experiment=fast) ;;
  paper) experiment=() ;;
  *) echo "schedule: must be fast or paper, got '$schedule'"; exit 2 ;;
esac
[ -n "$out" ] || { echo "OUT_DIR: missing (the folder of the run folders)"; exit 2; }
shift 2
dry=()
[ -z "${DRY_RUN:-}" ] || dry=(--dry-run)
common=("${experiment[@]}" progress=false keep_last=false "hydra.sweep.dir=$out"
        'hydra.sweep.subdir=${model.name}-s${seed}' hydra/launcher=two_at_a_time)
echo "training 10 runs on the $schedule schedule into $out/<model>-s<seed>/ as two sweeps${DRY_RUN:+ (dry run)}"
code=0
# longest first (results/paper/training.md, results/fast/training.md), so that two workers finish the sweep
# together rather than one idling for hours beside SG-DQN's run
stoppable .venv/bin/astg-train "${dry[@]}" -m model=sgdqn,astg,astg_temporal,sarl,astg_spatial,rgl seed=0 "${common[@]}" "$@" \
  || code=$?
stoppable .venv/bin/astg-train "${dry[@]}" -m seed=1,2 model=astg,sarl "${common[@]}" "$@" || code=$?
exit "$code"
