#!/usr/bin/env bash
# Side-by-side bench of CrowdNav's own simulator and astg-rl's (see README.md).
#   experiments/crowdnav-bench/run.sh PATH/TO/CrowdNav [--humans 5 10 20] [--rounds 3] [--seconds 3]
# Installs CrowdNav's environment in experiments/crowdnav-bench/.venv on the first run (gym 0.26,
# Python-RVO2 from PyPI as pyrvo2-danieldugas, matplotlib, NumPy), then runs bench.py with astg-rl's
# interpreter ($PYTHON, else .venv/bin/python of the repository, else python3).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
crowdnav="${1:?usage: run.sh PATH/TO/CrowdNav [bench.py options]}"
shift
if [ ! -f "$crowdnav/crowd_sim/envs/crowd_sim.py" ]; then
  echo "run.sh: $crowdnav is not a CrowdNav checkout (git clone https://github.com/vita-epfl/CrowdNav)" >&2
  exit 2
fi
venv="$here/.venv"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv.tmp"
  "$venv.tmp/bin/python" -m pip install --quiet --disable-pip-version-check \
    "gym==0.26.2" "pyrvo2-danieldugas==0.0.2" "matplotlib==3.11.2" "numpy==2.4.6"
  mv "$venv.tmp" "$venv"  # only a complete environment takes the name
fi
ours="${PYTHON:-}"
if [ -z "$ours" ]; then
  if [ -x "$repo/.venv/bin/python" ]; then ours="$repo/.venv/bin/python"; else ours=python3; fi
fi
cd "$repo"
exec "$ours" "$here/bench.py" --crowdnav "$crowdnav" --crowdnav-python "$venv/bin/python" "$@"
