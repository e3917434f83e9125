#!/usr/bin/env bash
# The shipped policies (issue #11): ASTG, ASTG spatial-only, ASTG temporal-only, SARL, RGL and SG-DQN on
# the fast schedule (experiment=fast), seed 0, plus seeds 1 and 2 for ASTG and SARL: ten runs into
# checkpoints/<model>-s<seed>/, two at a time (launch/train_runs.sh: skips finished runs, resumes killed
# ones, refuses a folder started on another schedule).
#   bash launch/fast.sh [CHECKPOINTS_DIR]   (default checkpoints; DRY_RUN=1 prints the commands only;
#                                            PARALLEL=N runs N at a time, default 2; ONLY="astg-s0 sarl-s0"
#                                            trains just those)
set -euo pipefail
cd "$(dirname "$0")/.."
exec bash launch/train_runs.sh fast "${1:-checkpoints}"
