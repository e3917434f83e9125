"""What a sweep (``astg-train -m``) reports at its end, whatever launcher ran its jobs.

A job that fails writes its one-line error to ``<sweep dir>/.failed/<job number>`` (jobs may run in
other processes or on other machines: submitit, joblib, Ray), and :class:`SweepReport`, a Hydra
callback run in the process that launched the sweep, reads them when the sweep ends; ``astg-train``
then exits 2 naming the failed jobs. A job's own run folder is never touched by this.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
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


JOB_STOP_WAIT_S = 120.0  # how long a stopped sweep waits for its jobs to save their round


def stop_marks(launcher: int) -> Path:
    """The folder where the workers of the sweep launched by process ``launcher`` mark that their job has
    saved its state after a SIGTERM (one empty file per worker pid; it exists only while the sweep stops)."""
    return Path(tempfile.gettempdir()) / f"astg-sweep-{launcher}-stopping"


def mark_saved() -> None:
    """Called by a launcher's worker once its job has saved its state on the signal: its parent, the
    sweep's launching process, is waiting for it (see :func:`stop_jobs_on_sigterm`)."""
    marks = stop_marks(os.getppid())
    if marks.is_dir():
        (marks / str(os.getpid())).touch()


def stop_jobs_on_sigterm() -> None:
    """For the process that launches a sweep: a SIGTERM sent to it alone (``kill PID``, a script's trap)
    is handed on to its child processes, the launcher's workers; each running job finishes its RL round,
    writes ``last.pt``, says so in its train.out and marks itself saved (:func:`mark_saved`), and a
    worker starts no further job. Once every worker has marked or ended (at most
    :data:`JOB_STOP_WAIT_S`), the workers are ended and this process ends as SIGTERM would (code 143):
    a rerun of the sweep resumes every job exactly. (The workers cannot simply exit: joblib's loky kills
    a dead worker's siblings, mid-round.) Before, the workers ran their jobs on for hours after the sweep
    was killed. Linux (``/proc``); elsewhere SIGTERM keeps its default."""
    import signal

    if not Path("/proc/self/stat").exists():
        return

    def stop(signum: int, frame) -> None:
        signal.signal(signum, signal.SIG_IGN)  # one stop; a second SIGTERM changes nothing
        marks = stop_marks(os.getpid())
        marks.mkdir(exist_ok=True)
        workers = [pid for pid in _child_processes(os.getpid()) if not _is_resource_tracker(pid)]
        for pid in _child_processes(os.getpid()):  # the trackers too: they clean up once all have ended
            _signal(pid, signum)
        unsaved = _wait_until_saved(workers, marks, JOB_STOP_WAIT_S)
        for pid in workers:
            _signal(pid, signal.SIGKILL)  # idle now: their jobs' state is saved
        shutil.rmtree(marks, ignore_errors=True)
        said = ("its running jobs saved their state" if not unsaved else
                f"{len(unsaved)} worker(s) did not say within {JOB_STOP_WAIT_S:g} s that their job was saved and were "
                f"killed (pids {unsaved}: those jobs resume from their last checkpoint)")
        print(f"astg-train: sweep stopped by {signal.Signals(signum).name}; {said}: run the same command to resume",
              file=sys.stderr, flush=True)
        os._exit(128 + signum)  # not sys.exit: the launcher would wait for, or start, jobs

    signal.signal(signal.SIGTERM, stop)


def _signal(pid: int, signum: int) -> None:
    try:
        os.kill(pid, signum)
    except ProcessLookupError:
        pass


def _child_processes(parent: int) -> list[int]:
    """The pids whose parent is ``parent`` (from ``/proc``)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:  # ended meanwhile
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == parent:
                found.append(int(entry.name))
    return found


def _is_resource_tracker(pid: int) -> bool:
    """multiprocessing's and loky's resource trackers: they outlive a signal to end after the others."""
    try:
        return b"resource_tracker" in Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False


def idle_worker_stops_on_sigterm() -> None:
    """In a launcher's worker, once it has run a job of ours: a SIGTERM that comes between jobs (the
    worker idles until the launcher ends it) marks the worker saved and starts no further job, instead
    of killing it (loky would then kill its busy siblings mid-round). A job's run replaces the handler
    with its own while it trains (:mod:`astg_rl.learning.preemption`) and puts this one back."""
    import signal

    from astg_rl.cli import train as cli_train

    def idle(signum: int, frame) -> None:
        cli_train._STOPPED_BY[0] = signum
        mark_saved()

    import multiprocessing

    loky = multiprocessing.current_process().name.startswith("LokyProcess")  # joblib's: Ray and submitit stop theirs
    if loky and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, idle)


def _wait_until_saved(pids: list[int], marks: Path, timeout: float) -> list[int]:
    """Until each of ``pids`` has ended (or is a zombie) or marked itself in ``marks``, at most
    ``timeout`` seconds; the pids still waited for then."""
    import time

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        waiting = []
        for pid in pids:
            try:
                state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
            except OSError:
                continue
            if state not in ("Z", "X") and not (marks / str(pid)).exists():
                waiting.append(pid)
        if not waiting:
            return []
        pids = waiting
        time.sleep(0.2)
    return pids
