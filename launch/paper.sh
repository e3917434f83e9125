#!/usr/bin/env bash
# The paper's protocol (issue #18): ASTG, ASTG spatial-only, ASTG temporal-only, SARL, RGL and SG-DQN,
# each on its SPEC schedule as it is (IL 3000 x 50 epochs, RL 10 000 episodes of 100 updates of 100, ...),
# seed 0, then seeds 1 and 2 of ASTG and SARL: ten runs into checkpoints/paper/<model>-s<seed>/, two at a
# time, one thread each (launch/train_runs.sh: skips finished runs, resumes killed ones from their compact
# last.pt, refuses a folder started on another schedule). A run takes hours to days here: commit each
# unfinished folder's config.yaml, command.txt, provenance.log, last.pt, best.pt, log.csv and train.out to
# continue in another session (launch/commit_state.sh), and rerun this script to go on.
#   bash launch/paper.sh [OUT_DIR]   (default checkpoints/paper; DRY_RUN=1 prints the commands only;
#                                     PARALLEL=N runs N at a time, default 2; ONLY="astg-s0 sarl-s0" trains
#                                     just those)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-checkpoints/paper}
bash launch/commit_state.sh --mark "$out"  # a fresh clone: the committed run files stay out of other commits
exec bash launch/train_runs.sh paper "$out"
