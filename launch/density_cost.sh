#!/usr/bin/env bash
# What a suite job costs at 20 humans against 5 (issue #42 item 5): the fast-schedule ASTG, SARL, RGL and
# SG-DQN (checkpoints/) and the ORCA robot on 200 test worlds of the suite's 5- and 20-human columns, then
# <out>/job_cost.md: each (method, column) job's wall seconds (one process, one thread), their ratio,
# and the ratio of the episodes' length to the goal (t_succ), which explains part of it. Resumable (the
# jobs are kept in <out>/jobs). The per-human cost of one update, and of one decision, is
# `astg-bench-models --scaling` (docs/performance.md).
#   bash launch/density_cost.sh [OUT]   (default results/density_cost; EPISODES=N, default 200)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-results/density_cost}
episodes=${EPISODES:-200}
start=$(date +%s)
set -x
.venv/bin/astg-eval checkpoints/astg-s0 checkpoints/sarl-s0 checkpoints/rgl-s0 checkpoints/sgdqn-s0 --baselines orca \
  --scenarios 5 20 --episodes "$episodes" --workers 1 --no-progress --resume --out "$out"
set +x
.venv/bin/python - "$out" <<'PY'
import json, sys
from pathlib import Path

out = Path(sys.argv[1])
results = json.loads((out / "metrics.json").read_text())["results"]
lines = ["| method | job at 5 humans (s) | job at 20 humans (s) | ratio | t_succ ratio (20 / 5) |", "|---|---|---|---|---|"]
for method, columns in results.items():
    seconds = [json.loads((out / "jobs" / method / f"{label}.json").read_text())["seconds"] for label in ("5", "20")]
    t_succ = columns["20"]["t_succ"] / columns["5"]["t_succ"]
    lines.append(f"| {method} | {seconds[0]:.1f} | {seconds[1]:.1f} | {seconds[1] / seconds[0]:.2f}x | {t_succ:.2f}x |")
(out / "job_cost.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
PY
echo "written to $out/ in $(( $(date +%s) - start )) s"
