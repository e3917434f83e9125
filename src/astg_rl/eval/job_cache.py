"""Finished (method, scenario) jobs of an evaluation, kept on disk so that a killed evaluation resumes.

Each job's metrics are written to ``<folder>/<method>/<scenario>.json`` as soon as the job ends
(``astg-eval`` keeps them in ``<out>/jobs``; ``astg-eval --resume`` reads them back),
together with its key: what the numbers depend on (a digest of the method's weights, the scenario's
env config with its seed, the number of episodes, γ, the device, and :data:`CACHE_VERSION` for the
code). A later evaluation reuses a file only when its key is the same and its digest (of the key and
the metrics) still matches, so a cached job is the job it would run, unedited; anything else is run
again. Bump :data:`CACHE_VERSION` with any
change to the simulator, the policies or the metrics that moves numbers.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any

from astg_rl.io import strict_json, write_json

CACHE_VERSION = 1  # bump when a change of code moves evaluation numbers: older cached jobs then rerun


def file_digest(path: str | Path) -> str:
    """A short sha256 of a file's bytes (a checkpoint's weights and config)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def job_digest(key: Any, metrics: Any) -> str:
    """sha256 of a job's key and metrics as stored (JSON): a job file whose numbers were edited or cut
    no longer matches it, and is run again rather than trusted."""
    return hashlib.sha256(json.dumps({"key": key, "metrics": metrics}, sort_keys=True).encode()).hexdigest()


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)


class JobCache:
    """Job results under ``folder``; with ``reuse`` false, jobs are stored but never read back."""

    def __init__(self, folder: str | Path, reuse: bool = True):
        self.folder, self.reuse = Path(folder), reuse

    def path(self, method: str, label: str) -> Path:
        return self.folder / _safe(method) / f"{_safe(label)}.json"

    def get(self, method: str, label: str, key: dict[str, Any]) -> dict[str, float] | None:
        """The cached metrics of a job with this key, or None (absent, unreadable or another key)."""
        if not self.reuse:
            return None
        saved = self._read(method, label)
        if saved is None or saved.get("key") != json.loads(json.dumps(strict_json(key))):
            return None
        if not isinstance(saved.get("metrics"), dict) or saved.get("digest") != job_digest(saved["key"], saved["metrics"]):
            return None  # incomplete or edited since it was written: run the job again
        return {k: (math.nan if v is None else v) for k, v in saved["metrics"].items()}  # null: no value

    def put(self, method: str, label: str, key: dict[str, Any], metrics: dict[str, float],
            seconds: float | None = None) -> None:
        """Stores a finished job; ``seconds``, its wall time, is kept beside it (not part of the key)."""
        path = self.path(method, label)
        path.parent.mkdir(parents=True, exist_ok=True)
        key, metrics = json.loads(json.dumps(strict_json(key))), json.loads(json.dumps(strict_json(metrics)))
        write_json(str(path), {"key": key, "metrics": metrics, "seconds": seconds, "digest": job_digest(key, metrics)})

    def seconds(self, method: str, label: str) -> float | None:
        """The stored wall time of a job, or None (absent, unreadable, or stored without one)."""
        seconds = (self._read(method, label) or {}).get("seconds")
        return float(seconds) if isinstance(seconds, (int, float)) else None

    def _read(self, method: str, label: str) -> dict[str, Any] | None:
        """A stored job file as a dict, or None (absent, unreadable or not a JSON object)."""
        try:
            saved = json.loads(self.path(method, label).read_text())
        except (OSError, ValueError):
            return None
        return saved if isinstance(saved, dict) else None
