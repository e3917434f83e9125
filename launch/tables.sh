#!/usr/bin/env bash
# The README's results from the shipped checkpoints (issue #11), with no training: every policy of
# checkpoints/ (the ten of launch/fast.sh and CrowdNav's CADRL, LSTM-RL and OM-SARL of launch/zoo.sh, all on
# the fast schedule) and the ORCA and straight baselines on the whole suite (the paper's nine scenarios and 20 dynamic humans (issue #42) x 1000 test
# episodes, the same worlds for every method, the paper's rows alongside), the ablation render (one test
# episode of ASTG, spatial-only and temporal-only side by side, humans coloured by attention) and the
# time-to-quality curves; then, for the shipped checkpoints into results/fast with 1000 episodes, the
# generated blocks of README.md and docs/results.md are refilled from them (launch/sync_readme.py). Resumable: finished
# (method, scenario) jobs are kept in <out>/jobs and reused after a kill (results/fast/ is tracked by
# git: commit it to continue in another session). Only runs trained to the end (summary.json) are
# evaluated.
#   bash launch/tables.sh [CHECKPOINTS_DIR] [OUT]   (defaults checkpoints, results/fast; EPISODES=N for a
#                                                    shorter check, WORKERS=N, default the cores)
set -euo pipefail
cd "$(dirname "$0")/.."
ck=${1:-checkpoints}
out=${2:-results/fast}
episodes=${EPISODES:-1000}
workers=${WORKERS:-$(nproc)}
render_episode=${RENDER_EPISODE:-3}
runs=()
for name in astg-s0 astg-s1 astg-s2 astg_spatial-s0 astg_temporal-s0 sarl-s0 sarl-s1 sarl-s2 rgl-s0 sgdqn-s0 \
            zoo/cadrl-s0 zoo/lstm_rl-s0 zoo/om_sarl-s0; do
  if [ -f "$ck/$name/summary.json" ]; then runs+=("$ck/$name"); else echo "skipping $ck/$name: not trained to the end"; fi
done
imitation_of() {  # the imitation optimizer a run folder was trained with (runs before the key: Adam)
  if grep -q '^  il_optimizer: sgd' "$1/config.yaml"; then echo "SGD IL"; else echo "Adam IL"; fi
}
curves=() labels=()  # the time-to-quality curves that exist here
for entry in "$ck/astg-s0|fast (astg-s0)" "$ck/astg-s1|fast (astg-s1)" "$ck/astg-s2|fast (astg-s2)" \
             "experiments/fast-sweep/B-il500x20-rl1000x40|runner-up B: IL 500, 40 updates/ep" \
             "experiments/fast-sweep/D-il1000x20-rl2400x10|runner-up D: 10 updates/ep" \
             "experiments/fast-sweep/full-protocol|full protocol, launch/full_protocol_30min.sh"; do
  folder=${entry%%|*}
  if [ -f "$folder/log.csv" ]; then curves+=("$folder"); labels+=("${entry#*|} ($(imitation_of "$folder"))"); fi
done
mkdir -p "$out"
start=$(date +%s)
set -x
.venv/bin/astg-eval "${runs[@]}" --baselines orca straight --published --episodes "$episodes" --scenarios paper 20 \
  --workers "$workers" --out "$out" --resume --no-progress
.venv/bin/astg-eval "$ck/astg-s0" "$ck/astg_spatial-s0" "$ck/astg_temporal-s0" --no-baselines \
  --render "$render_episode" --render-scenario 5 --render-only --no-gif --out "$out/ablation"
.venv/bin/astg-progress "${curves[@]}" --labels "${labels[@]}" --minutes 30 --out "$out/time_to_quality.png" \
  --write "$out/time_to_quality.md"
.venv/bin/astg-progress "${runs[@]}" --summary --write "$out/training.md"
if [ "$ck" = checkpoints ] && [ "$out" = results/fast ] && [ "$episodes" = 1000 ]; then
  .venv/bin/python launch/sync_readme.py  # the generated blocks of README.md and docs/ (<!-- from results/fast/... -->)
fi
set +x
echo "written to $out/ in $(( $(date +%s) - start )) s"
