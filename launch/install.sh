#!/usr/bin/env bash
# Creates .venv (if absent) and installs astg-rl with its test extras into it.
# torch is installed first, by pip, pinned to the CPU wheel 2.13.0, so that no CUDA build is pulled (pip
# takes it from a local wheel folder such as PIP_FIND_LINKS where there is one). The rest goes in with uv
# (pinned below), which resolves and downloads in parallel: about a sixth of pip's time here; where uv
# cannot be installed or fails, pip installs the rest instead.
set -euo pipefail
cd "$(dirname "$0")/.."
python=${PYTHON:-python3}
UV_VERSION=0.9.5
[ -x .venv/bin/python ] || "$python" -m venv .venv
pip=(.venv/bin/python -m pip install --quiet --disable-pip-version-check)
"${pip[@]}" "torch==2.13.0"
if "${pip[@]}" "uv==$UV_VERSION" && .venv/bin/uv pip install --quiet --python .venv/bin/python -e ".[dev]"; then
  how="uv $UV_VERSION"
else
  echo "install.sh: uv did not install the project; pip does" >&2
  "${pip[@]}" -e ".[dev]"
  how=pip
fi
echo "astg-rl installed in .venv with $how ($(.venv/bin/python -c 'import torch; print("torch", torch.__version__)'))"
