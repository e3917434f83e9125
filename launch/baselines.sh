#!/usr/bin/env bash
# The README's baseline table: ORCA robot and straight-to-goal on the whole suite, 1000 test episodes each.
set -euo pipefail
cd "$(dirname "$0")/.."
.venv/bin/astg-eval --episodes 1000 --batch 100 --out "${1:-results/baselines}" --resume --no-progress
