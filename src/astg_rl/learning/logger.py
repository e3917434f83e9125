"""Run logging: a CSV file always (run_dir/log.csv), wandb beside it when configured.

Rows are long-format ``step,key,value,wall_s``; keys follow ``train/…``, ``eval/…``, ``time/…``;
``wall_s`` is the run's wall time across resumes (for time-to-quality curves).
A resumed run truncates the CSV to where its checkpoint was taken, so no row is counted twice.

wandb holds every row log.csv holds, at the step log.csv gives it: each logged dict is one wandb history
row carrying ``step`` (log.csv's step: the RL episode, 0 during imitation), the x-axis of every chart, so
rows that share a step (imitation's epochs) are all kept. A resumed run starts a new wandb run in the
same group (the run folder's name) and first logs log.csv's rows up to the checkpoint into it: whatever
a killed process had not written, the resumed wandb run holds the whole record (the earlier wandb runs
of the group hold what they had flushed). wandb is offline unless ``logger.mode=online``; with
``mode=disabled`` (tests, CI) it is a no-op that touches neither disk nor network.
"""

from __future__ import annotations

import csv
import hashlib
import math
import time
from pathlib import Path
from typing import Any, Mapping

from astg_rl.checkpoint import CheckpointError
from astg_rl.io import first_line
from astg_rl.config import ConfigError
from astg_rl.io import write_error
from astg_rl.run_files import LOG


class RunLogger:
    """Logs metric dicts at a step. ``logger`` is the run's logger section (backend, project, mode);
    ``config`` the resolved run config that wandb records."""

    def __init__(self, run_dir: Path, logger, config: Mapping[str, Any], resume_state: dict | None = None):
        self.path = Path(run_dir) / LOG
        self.start = time.time()
        self.offset = 0.0 if resume_state is None else float(resume_state.get("wall_s", 0.0))
        self.wandb_id = None if resume_state is None else resume_state.get("wandb_id")
        self._wandb = None
        if logger.backend == "wandb":  # first: a wandb that cannot start leaves the CSV as it was
            self._wandb = _start_wandb(logger, run_dir, config)  # a resume: a new run of the group
            self.wandb_id = self._wandb.id
        cut = 0 if resume_state is None else int(resume_state["csv_bytes"])
        try:
            if cut and not self.path.exists():  # the rows the checkpoint covers would be lost
                raise CheckpointError(f"{str(self.path)!r} is missing, and the checkpoint covers {cut} bytes of it; "
                                      f"put back the log.csv committed with last.pt")
            if self.path.exists():  # a fresh run starts the file anew; a resumed one cuts it to its checkpoint
                if self.path.stat().st_size < cut:
                    raise CheckpointError(f"{str(self.path)!r} is older than the checkpoint (it ends before the "
                                          f"{cut} bytes logged by then); commit log.csv with last.pt")
                digest = None if resume_state is None else resume_state.get("csv_sha256")  # checkpoints since #44
                if digest is not None and _head_digest(self.path, cut) != digest:
                    raise CheckpointError(f"{str(self.path)!r} is not the log the checkpoint was written with (its "
                                          f"first {cut} bytes differ); put back the log.csv committed with last.pt")
                with open(self.path, "r+b") as f:
                    f.truncate(cut)
            new = not self.path.exists() or self.path.stat().st_size == 0
            if self._wandb is not None and not new:  # the record so far, whatever the killed run had written
                self._replay(self.path)
            self._file = open(self.path, "a", newline="")
            self._csv = csv.writer(self._file)
            if new:
                self._csv.writerow(["step", "key", "value", "wall_s"])
                self._file.flush()
        except OSError as err:
            raise write_error(str(self.path), err) from None

    def wall_s(self) -> float:
        """Seconds of the run so far, across resumes (what a killed session ran after its last
        checkpoint is not counted)."""
        return self.offset + time.time() - self.start

    def log(self, metrics: dict[str, Any], step: int) -> None:
        wall = self.wall_s()
        try:
            for key, value in metrics.items():
                value = float(value) if value is not None else math.nan
                self._csv.writerow([step, key, f"{value:.6g}", f"{wall:.1f}"])
            self._file.flush()
        except OSError as err:
            raise write_error(str(self.path), err) from None
        if self._wandb is not None:
            self._wandb.log({**_finite_or_nan(metrics), WANDB_STEP: step})

    def _replay(self, path: Path) -> None:
        """Logs log.csv's rows to wandb as they were logged: consecutive rows of one step and wall time
        form one history row (until a key repeats)."""
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
        group: dict[str, float] = {}
        mark = None
        for row in rows:
            here = (row["step"], row["wall_s"])
            if group and (here != mark or row["key"] in group):
                self._wandb.log({**group, WANDB_STEP: int(mark[0])})
                group = {}
            group[row["key"]], mark = float(row["value"]), here
        if group:
            self._wandb.log({**group, WANDB_STEP: int(mark[0])})

    def state(self) -> dict[str, Any]:
        """What a resume needs of the log: its length and the sha256 of its content so far (a resume
        checks the file against both), the wandb run, the wall time."""
        self._file.flush()
        size = self.path.stat().st_size
        return {"csv_bytes": size, "csv_sha256": _head_digest(self.path, size), "wandb_id": self.wandb_id,
                "wall_s": self.wall_s()}

    def close(self) -> None:
        """Closes the CSV and finishes the wandb run. ``finish`` returns once wandb's service has the
        run's last record, not once it has written it: where no other wandb run is open in this process,
        the service is also shut down and waited for, so the run's files are whole when training returns."""
        self._file.close()
        if self._wandb is not None:
            import wandb

            self._wandb.finish()
            if wandb.run is None:
                wandb.teardown()


WANDB_STEP = "step"  # the key of log.csv's step in every wandb history row: the charts' x-axis


def _finite_or_nan(metrics: Mapping[str, Any]) -> dict[str, float]:
    return {key: float(value) if value is not None else math.nan for key, value in metrics.items()}


def _start_wandb(logger, run_dir: Path, config: Mapping[str, Any]):
    """wandb.init for this run, in the group of its folder's name, with log.csv's step as every chart's
    x-axis (mode "disabled" gives wandb's no-op run: tests, CI), or ConfigError."""
    try:
        import wandb

        run = wandb.init(project=logger.project, mode=logger.mode, dir=str(run_dir), name=Path(run_dir).name,
                         group=Path(run_dir).name, config=dict(config))
        run.define_metric(WANDB_STEP)
        run.define_metric("*", step_metric=WANDB_STEP)
        return run
    except Exception as err:  # wandb raises its own types (no network, bad settings)
        raise ConfigError(f"logger: wandb could not start ({first_line(err, 160)})") from None


def _head_digest(path: Path, size: int) -> str:
    """sha256 of the first ``size`` bytes of a file."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        left = size
        while left > 0:
            chunk = f.read(min(left, 1 << 20))
            if not chunk:
                break
            digest.update(chunk)
            left -= len(chunk)
    return digest.hexdigest()
