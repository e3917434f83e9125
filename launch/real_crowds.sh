#!/usr/bin/env bash
# Training among recorded people (issue #41): the ETH/UCY leave-one-out protocol on the fast schedule
# (experiment=fast), seed 0: ASTG with each of eth, hotel, univ, zara1, zara2 held out, then SARL with
# zara1 held out, into checkpoints/real/<model>-loo-<scene>-s0/ (env=eth_ucy_loo trains on the other
# scenes, zara3 and uni_examples; the run's final test is its held-out scene). Training shows each world's
# 20 people nearest the robot (env.recording.max_people=20: four times cheaper than UNIV's 75 slots; the
# evaluation, launch/real_tables.sh, shows everyone). Two runs at a time; like launch/fast.sh, a finished run
# has nothing to do, a killed one resumes exactly, a folder of another config is refused, and each job's
# output is in <run>/train.out.
#   bash launch/real_crowds.sh [OVERRIDE...]   (DRY_RUN=1: each job says what it would do)
# The recordings: $ASTG_RL_ETH_UCY, else ../shared/data/eth_ucy beside the repository.
set -uo pipefail
cd "$(dirname "$0")/.."
source launch/stoppable.sh
if [ -z "${ASTG_RL_ETH_UCY:-}" ] && [ -d ../shared/data/eth_ucy ]; then
  export ASTG_RL_ETH_UCY="$(cd ../shared/data/eth_ucy && pwd)"
fi
[ -n "${ASTG_RL_ETH_UCY:-}" ] || { echo "ASTG_RL_ETH_UCY: not set (the folder of the ETH/UCY recordings)"; exit 2; }
dry=()
[ -z "${DRY_RUN:-}" ] || dry=(--dry-run)
common=(experiment=fast env=eth_ucy_loo env.recording.max_people=20 seed=0 progress=false keep_last=false
        hydra.sweep.dir=checkpoints/real 'hydra.sweep.subdir=${model.name}-loo-${env.recording.held_out}-s${seed}'
        hydra/launcher=two_at_a_time)
code=0
stoppable .venv/bin/astg-train "${dry[@]}" -m model=astg env.recording.held_out=univ,zara1,eth,hotel,zara2 "${common[@]}" "$@" \
  || code=$?
stoppable .venv/bin/astg-train "${dry[@]}" -m model=sarl env.recording.held_out=zara1 "${common[@]}" "$@" || code=$?
exit "$code"
