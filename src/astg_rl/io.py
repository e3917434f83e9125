"""Atomic file writes: a file is either its old self or complete, never half-written.

A write that fails (a full disk, a folder that cannot be written) raises :class:`WriteError` with one
line that says which file and why, and leaves the previous file as it was.
"""

from __future__ import annotations

import errno
import json
import math
import os
import shutil
import tempfile
from typing import Any, Callable

LOW_SPACE_BYTES = 1 << 20  # less free space than this after a failed write reads as a full disk


class WriteError(RuntimeError):
    """A file or folder could not be written; the message names it and the reason."""


def _reason(err: BaseException, folder: str) -> str:
    if isinstance(err, OSError) and err.errno == errno.ENOSPC:
        return "no space left on device"
    try:
        if shutil.disk_usage(folder).free < LOW_SPACE_BYTES:
            return "no space left on device"  # torch's writer reports a full disk as "unexpected pos"
    except OSError:
        pass
    if isinstance(err, OSError) and err.strerror:
        return err.strerror
    return shortened(str(err).strip().splitlines()[-1], 160) if str(err).strip() else type(err).__name__


def shortened(text: str, limit: int = 120) -> str:
    """``text``, cut at a word boundary with "…" when longer than ``limit`` characters."""
    if len(text) <= limit:
        return text
    head = text[:limit]
    cut = head.rsplit(" ", 1)[0] if " " in head else head
    return cut.rstrip(" ,;:") + "…"


def first_line(err: BaseException, limit: int = 120) -> str:
    """The first line of an error's message (its type's name when the message is empty), shortened to
    ``limit`` characters at a word boundary: what a one-line error quotes of the error behind it."""
    return shortened((str(err).strip().splitlines() or [type(err).__name__])[0], limit)


def write_error(path: str, err: BaseException, intact: bool = False) -> WriteError:
    """The one-line :class:`WriteError` for a failed write of ``path`` (a full disk says so)."""
    tail = "; the previous file is intact" if intact else ""
    return WriteError(f"{path!r} could not be written ({_reason(err, os.path.dirname(os.path.abspath(path)))}){tail}")


def ensure_writable(folder: str) -> str:
    """Checks, before any work is done, that files can be written in ``folder``; the folders it had to
    create for the check are removed again, so a check leaves no trace."""
    missing, parent = [], os.path.abspath(folder)
    while not os.path.exists(parent):
        missing.append(parent)
        parent = os.path.dirname(parent)
    try:
        os.makedirs(folder, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".write-check-")
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise WriteError(f"{folder!r} is not writable ({_reason(err, parent)})") from None
    finally:
        for path in missing:  # deepest first
            try:
                os.rmdir(path)
            except OSError:
                pass
    return folder


TEMP_PREFIX = ".astg-tmp-"  # this library's half-written files: the only ones a run folder's holder removes


def atomic_write(path: str, write: Callable[[str], None]) -> str:
    """Calls ``write(tmp_path)`` on a temporary file beside ``path``, then renames it onto ``path``."""
    folder = os.path.dirname(os.path.abspath(path))
    try:
        os.makedirs(folder, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=TEMP_PREFIX, suffix=os.path.splitext(path)[1])
        os.close(fd)
    except OSError as err:
        raise write_error(path, err) from None
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600 files; give the usual permissions
        os.replace(tmp, path)
    except (OSError, RuntimeError) as err:  # torch's writer raises RuntimeError on a failed write
        _remove(tmp)
        raise write_error(path, err, intact=os.path.exists(path)) from None  # "intact" only if there was one
    except BaseException:
        _remove(tmp)
        raise
    return path


def _remove(path: str) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def strict_json(value: Any) -> Any:
    """NaN and ±inf (no success to average, no human to be near) become null: strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    return value


def write_json(path: str, data: Any) -> str:
    """Writes ``data`` as indented, strict JSON (non-finite numbers as null), atomically."""

    def dump(tmp: str) -> None:
        with open(tmp, "w") as f:
            json.dump(strict_json(data), f, indent=2, allow_nan=False)

    return atomic_write(path, dump)
