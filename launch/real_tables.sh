#!/usr/bin/env bash
# The real-crowds table (issue #41): every shipped policy — the paper-protocol runs (checkpoints/paper), the
# fast-schedule runs (checkpoints/), CrowdNav's zoo, the visible-robot runs, the leave-one-out runs trained
# among recorded people (checkpoints/real) — and the ORCA and straight baselines on the five ETH/UCY scenes
# (astg-eval --scenarios real: each scene on as many test worlds as its recording allows, up to 1000, the
# same worlds for every method). One astg-eval per family into <out>/<family>/ (its jobs kept and reused
# after a kill: commit results/real to continue in another session), then <out>/real.md joins them, one row
# per policy named <family>/<run>. Only runs trained to the end (summary.json) are evaluated.
#   bash launch/real_tables.sh [OUT]   (default results/real; EPISODES=N for a shorter check, WORKERS=N)
# The recordings: $ASTG_RL_ETH_UCY, else ../shared/data/eth_ucy beside the repository.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-results/real}
episodes=${EPISODES:-1000}
workers=${WORKERS:-$(nproc)}
if [ -z "${ASTG_RL_ETH_UCY:-}" ] && [ -d ../shared/data/eth_ucy ]; then
  export ASTG_RL_ETH_UCY="$(cd ../shared/data/eth_ucy && pwd)"
fi
[ -n "${ASTG_RL_ETH_UCY:-}" ] || { echo "ASTG_RL_ETH_UCY: not set (the folder of the ETH/UCY recordings)"; exit 2; }
finished() {  # the run folders under $1 trained to the end
  for folder in "$1"/*/; do [ -f "$folder/summary.json" ] && echo "${folder%/}"; done; true
}
start=$(date +%s)
families=()
for family in paper fast zoo visible real; do
  case "$family" in
    fast) source=checkpoints ;;
    *) source="checkpoints/$family" ;;
  esac
  mapfile -t runs < <(finished "$source" | grep -v '/\(paper\|zoo\|visible\|real\)$')
  baselines=(--no-baselines)
  [ "$family" = paper ] && baselines=(--baselines orca straight)  # once
  [ "${#runs[@]}" -gt 0 ] || { echo "skipping $family: no finished run under $source"; continue; }
  families+=("$family")
  .venv/bin/astg-eval "${runs[@]}" "${baselines[@]}" --scenarios real --episodes "$episodes" \
    --workers "$workers" --no-progress --resume --out "$out/$family"
done
.venv/bin/python - "$out" "${families[@]}" <<'PY'
import json, sys
from pathlib import Path
from astg_rl.eval.tables import one_row_per_method, real_table
from astg_rl.io import atomic_write
out, families = Path(sys.argv[1]), sys.argv[2:]
rows, worlds, labels = {}, {}, None
for family in families:
    data = json.loads((out / family / "metrics.json").read_text())
    labels, worlds = data["scenarios"], data["worlds"]
    for name, row in one_row_per_method(data["results"]).items():
        rows[name if name in ("orca", "straight") else f"{family}/{name}"] = row
text = real_table(rows, labels, worlds) + "\n"
atomic_write(str(out / "real.md"), lambda p: Path(p).write_text(text))
print(text)
PY
echo "real-crowds table: $out/real.md ($(( $(date +%s) - start )) s)"
