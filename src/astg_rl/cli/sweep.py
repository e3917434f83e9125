"""What a sweep (``astg-train -m``) reports at its end, whatever launcher ran its jobs.

A job that fails writes its one-line error to ``<sweep dir>/.failed/<job number>`` (jobs may run in
other processes or on other machines: submitit, joblib, Ray), and :class:`SweepReport`, a Hydra
callback run in the process that launched the sweep, reads them when the sweep ends; ``astg-train``
then exits 2 naming the failed jobs. A job's own run folder is never touched by this.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback

from astg_rl.io import atomic_write

FAILED = ".failed"  # under the sweep folder: one file per failed job, holding its error line
MULTIRUN = "multirun.yaml"  # Hydra's record of a sweep's config, in its folder
DRY_RUN = "ASTG_TRAIN_DRY_RUN"  # set by ``astg-train --dry-run`` for its jobs, wherever a launcher runs them


def dry_run() -> bool:
    """True in ``astg-train --dry-run`` and its jobs (they only say what they would do)."""
    return os.environ.get(DRY_RUN) == "1"


@dataclass
class Report:
    """The end of one sweep: its failed jobs {number: error line}, and whether the jobs' stderr reached
    this terminal as printed (basic and joblib launchers; submitit writes each job's into its own log, Ray
    prefixes it with its worker)."""

    failed: dict[int, str]
    lines_shown: bool


_reports: list[Report] = []  # each sweep that ended in this process


def failure_folder(sweep_dir: str | Path) -> Path:
    """Where a sweep's jobs record their failures: ``.failed`` (``.failed-dry-run`` for a dry run, so
    that one never touches a real sweep's records)."""
    return Path(sweep_dir) / (f"{FAILED}-dry-run" if dry_run() else FAILED)


def record_failure(sweep_dir: str | Path, job: int, line: str) -> None:
    """Marks job ``job`` of the sweep in ``sweep_dir`` as failed with its one-line error."""
    atomic_write(str(failure_folder(sweep_dir) / str(job)), lambda p: Path(p).write_text(line + "\n"))


def failed_jobs(sweep_dir: str | Path) -> dict[int, str]:
    """{job number: error line} of the jobs of a sweep that failed."""
    folder = failure_folder(sweep_dir)
    if not folder.is_dir():
        return {}
    return {int(p.name): p.read_text().strip() for p in sorted(folder.iterdir(), key=lambda p: int(p.name))
            if p.name.isdigit()}


def last_report() -> Report | None:
    """The last sweep that ended in this process (None: no sweep ended here)."""
    return _reports[-1] if _reports else None


class SweepReport(Callback):
    """Hydra callback (``hydra.callbacks`` in configs/train.yaml): clears the failed-job records of an
    earlier sweep into the same folder at the start (so a job that failed then and runs now is not
    reported again), collects this sweep's at the end. A dry run (``astg-train --dry-run``) leaves the
    sweep folder's ``multirun.yaml`` as it was (Hydra writes its own there at the start)."""

    def on_multirun_start(self, config: Any, **kwargs: Any) -> None:
        shutil.rmtree(failure_folder(config.hydra.sweep.dir), ignore_errors=True)
        record = Path(config.hydra.sweep.dir) / MULTIRUN
        self._multirun = (record.read_bytes() if record.is_file() else None) if dry_run() else False

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        launcher = str(config.hydra.launcher.get("_target_", ""))
        # submitit writes each job's stderr into its own log, Ray prefixes it with the worker's pid (or
        # keeps it on another node): only the basic and joblib launchers show a job's line as it was printed
        shown = not any(name in launcher for name in ("submitit", "ray"))
        _reports.append(Report(failed_jobs(config.hydra.sweep.dir), lines_shown=shown))
        kept, record = getattr(self, "_multirun", False), Path(config.hydra.sweep.dir) / MULTIRUN
        if kept is False:
            return
        shutil.rmtree(failure_folder(config.hydra.sweep.dir), ignore_errors=True)  # read: a dry run leaves none
        if kept is not None:
            atomic_write(str(record), lambda p: Path(p).write_bytes(kept))
            return
        record.unlink(missing_ok=True)  # a dry run into a new folder: Hydra's record goes, and the folder if empty
        if record.parent.is_dir() and not any(record.parent.iterdir()):
            record.parent.rmdir()
