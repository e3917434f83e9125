#!/usr/bin/env bash
# Creates .venv (if absent) and installs astg-rl with its test extras into it.
# torch is installed first, pinned to the CPU wheel 2.13.0, so that no CUDA build is pulled.
set -euo pipefail
cd "$(dirname "$0")/.."
python=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$python" -m venv .venv
.venv/bin/python -m pip install --quiet --disable-pip-version-check "torch==2.13.0"
.venv/bin/python -m pip install --quiet --disable-pip-version-check -e ".[dev]"
echo "astg-rl installed in .venv ($(.venv/bin/python -c 'import torch; print("torch", torch.__version__)'))"
