#!/usr/bin/env bash
# The measurements of docs/cluster.md (issue #21): the smoke sweep of 2 methods x 2 seeds run one job after
# another (basic launcher), through submitit_local and through Ray, with its wall time and whether every
# job's test metrics are identical across the three; then the suite of one checkpoint on 2 local workers
# and on 2 Ray workers (wall time, metrics.json identical). Prints a markdown table.
#   bash launch/cluster_bench.sh [OUT_DIR]   (default /tmp/astg-cluster-bench; needs the [cluster,ray] extras)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-/tmp/astg-cluster-bench}
rm -rf "$out"
mkdir -p "$out"
export WANDB_MODE=disabled
seconds() { local start=$SECONDS; "$@" > "$out/last.log" 2>&1 || { tail -5 "$out/last.log"; exit 1; }; echo $((SECONDS - start)); }

declare -A wall
for launcher in basic submitit_local ray; do
  extra=()
  [ "$launcher" != ray ] || extra=(+hydra.launcher.ray.init.num_cpus=2)
  wall[$launcher]=$(seconds .venv/bin/astg-train -m "hydra/launcher=$launcher" "${extra[@]}" experiment=smoke \
    model=sarl,rgl seed=0,1 eval.episodes=20 "hydra.sweep.dir=$out/sweep-$launcher")
done
for backend in local ray; do
  wall[eval-$backend]=$(seconds .venv/bin/astg-eval checkpoints/sarl-s0 --baselines orca --scenarios 5 10 \
    --episodes 100 --workers 2 --backend "$backend" --no-progress --replace --out "$out/eval-$backend")
done

.venv/bin/python - "$out" "${wall[basic]}" "${wall[submitit_local]}" "${wall[ray]}" "${wall[eval-local]}" \
  "${wall[eval-ray]}" <<'PY'
import json, sys
from pathlib import Path
out, basic, local, ray, eval_local, eval_ray = sys.argv[1], *map(int, sys.argv[2:])
def tests(launcher):
    return {p.parent.name: json.loads(p.read_text())["test"] for p in sorted(Path(out, f"sweep-{launcher}").glob("*/summary.json"))}
runs = tests("basic")
same = {l: tests(l) == runs for l in ("submitit_local", "ray")}
metrics = {b: Path(out, f"eval-{b}", "metrics.json").read_bytes() for b in ("local", "ray")}
print("| what | one after another / 2 local workers | submitit_local | Ray |")
print("|---|---|---|---|")
print(f"| smoke sweep, {len(runs)} jobs (wall s) | {basic} | {local} | {ray} |")
print(f"| every job's test metrics as one after another | – | {same['submitit_local']} | {same['ray']} |")
print(f"| suite of checkpoints/sarl-s0 + ORCA, 2 scenarios x 100 episodes (wall s) | {eval_local} | – | {eval_ray} |")
print(f"| metrics.json as 2 local workers | – | – | {metrics['ray'] == metrics['local']} |")
PY
