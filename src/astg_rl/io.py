"""Atomic file writes: a file is either its old self or complete, never half-written."""

from __future__ import annotations

import json
import math
import os
import tempfile
from typing import Any, Callable


def atomic_write(path: str, write: Callable[[str], None]) -> str:
    """Calls ``write(tmp_path)`` on a temporary file beside ``path``, then renames it onto ``path``."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-", suffix=os.path.splitext(path)[1])
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600 files; give the usual permissions
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def _strict(value: Any) -> Any:
    """NaN and ±inf (no success to average, no human to be near) become null: strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(v) for v in value]
    return value


def write_json(path: str, data: Any) -> str:
    """Writes ``data`` as indented, strict JSON (non-finite numbers as null), atomically."""

    def dump(tmp: str) -> None:
        with open(tmp, "w") as f:
            json.dump(_strict(data), f, indent=2, allow_nan=False)

    return atomic_write(path, dump)
