#!/usr/bin/env bash
# CrowdNav's other value networks and setting (issue #22) on the fast schedule (experiment=fast), seed 0:
# CADRL, LSTM-RL and OM-SARL into checkpoints/zoo/<model>-s0/, then ASTG and SARL with the robot visible to
# the humans (env.robot.visible=true) into checkpoints/visible/<model>-s0/. Two sweeps of astg-train, one
# run after another (the basic launcher; another one by override, e.g. hydra/launcher=two_at_a_time). Like
# launch/fast.sh: a finished run has nothing to do, a killed one resumes, a folder of another config is
# refused, a finished run drops its last.pt and each job's output is in <run>/train.out.
#   bash launch/zoo.sh [OVERRIDE...]   (DRY_RUN=1: each job says what it would do)
set -uo pipefail
cd "$(dirname "$0")/.."
source launch/stoppable.sh
dry=()
[ -z "${DRY_RUN:-}" ] || dry=(--dry-run)
common=(experiment=fast seed=0 progress=false keep_last=false 'hydra.sweep.subdir=${model.name}-s${seed}')
code=0
stoppable .venv/bin/astg-train "${dry[@]}" -m model=cadrl,lstm_rl,om_sarl hydra.sweep.dir=checkpoints/zoo "${common[@]}" "$@" \
  || code=$?
stoppable .venv/bin/astg-train "${dry[@]}" -m model=astg,sarl env.robot.visible=true hydra.sweep.dir=checkpoints/visible \
  "${common[@]}" "$@" || code=$?
exit "$code"
