#!/usr/bin/env bash
# Dense crowds (issue #42): ASTG (seeds 0, 1, 2) and SARL (seed 0) trained on every density at once
# (env=density_mix: each world draws 5-20 circle crossers and 0-8 static humans), on the fast schedule
# (experiment=fast), validated on the training world and on the suite's 15- and 20-human columns, best.pt
# by the worst success of the three (algorithm.best_by=worst_success), into checkpoints/dense/<model>-s<seed>/.
# Like launch/fast.sh: a finished run has nothing to do, a killed one resumes exactly, a folder of another
# config is refused, each job's output is in <run>/train.out, and `kill` of this script stops the sweep
# with every running job's state saved (launch/stoppable.sh).
#   bash launch/dense.sh [OVERRIDE...]   (DRY_RUN=1: each job says what it would do; hydra.launcher.n_jobs=1
#       runs one at a time, beside another training)
set -uo pipefail
cd "$(dirname "$0")/.."
source launch/stoppable.sh
dry=()
[ -z "${DRY_RUN:-}" ] || dry=(--dry-run)
common=(experiment=fast env=density_mix 'algorithm.val_scenarios=[15,20]' algorithm.best_by=worst_success
        progress=false keep_last=false hydra.sweep.dir=checkpoints/dense 'hydra.sweep.subdir=${model.name}-s${seed}'
        hydra/launcher=two_at_a_time)
stoppable .venv/bin/astg-train "${dry[@]}" -m model=astg,sarl seed=0 "${common[@]}" "$@" && \
  stoppable .venv/bin/astg-train "${dry[@]}" -m model=astg seed=1,2 "${common[@]}" "$@"
