"""``astg-train``: Deep V-learning of a crowd-navigation value network (SPEC §2), from Hydra configs.

    astg-train                                        # ASTG on the training world, the SPEC protocol
    astg-train experiment=quickstart                  # a few minutes
    astg-train model=sarl seed=1 env_batch=32
    astg-train -m model=astg,sarl seed=0,1,2          # a sweep
    astg-train resume=runs/astg-train_mix-s0-...      # continue a killed run from its last checkpoint
    astg-train --dry-run -m model=astg,sarl ...       # what each job would do (start, resume, skip, refuse)

The run itself is :func:`astg_rl.learning.train.train`; this module is the Hydra entry point.
"""

from __future__ import annotations

import os
import re
import sys
import traceback
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import hydra
from hydra.errors import HydraException, OverrideParseException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from astg_rl.cli import EXIT_BAD_INPUT, KNOWN_ERRORS, one_line, quiet_torchrl
from astg_rl.cli.sweep import (
    DRY_RUN, dry_run, idle_worker_stops_on_sigterm, last_report, mark_saved, record_failure, stop_jobs_on_sigterm,
)
from astg_rl.config import CONFIG_DIR
from astg_rl.learning.algorithms import starts_with_imitation
from astg_rl.learning.preemption import Preempted, hand_on
from astg_rl.learning.run_folder import (
    check_no_environment_reads, check_run, folder_holder, in_use, prepare_run, sweep_job_resume,
)
from astg_rl.run_files import CONFIG, LAST, SUMMARY, TRAIN_OUT


@hydra.main(config_path=str(CONFIG_DIR), config_name="train", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> None:
    from hydra.core.hydra_config import HydraConfig

    from hydra.types import RunMode

    hc = HydraConfig.get()
    overrides = list(hc.overrides.task)
    ignored = ignored_launcher_keys(hc.launcher, hc.mode == RunMode.MULTIRUN)
    if ignored:
        print(f"astg-train: {ignored}", file=sys.stderr)
        sys.exit(2)
    if hc.mode == RunMode.MULTIRUN:  # each job in the folder Hydra made for it; one failed job ends no other
        run_dir = Path(hc.runtime.output_dir)
        prog = f"astg-train: job {hc.job.num} ({' '.join(overrides)})"
        inside = os.path.relpath(run_dir)
        cfg.run_dir = str(run_dir) if inside.startswith("..") else inside  # config.yaml names the job's folder, and
        overrides.append(f"run_dir={cfg.run_dir}")  # so does command.txt, which then retrains into this very folder
        with FolderLog(run_dir).copying() as folder_log:
            try:
                code, line = _train(cfg, run_dir, overrides, prog, folder_log)
            except Exception as err:  # a defect, not bad input: its traceback into train.out, the others go on
                traceback.print_exc()
                # a run that failed before it started (no config.yaml) leaves its folder as it was: no train.out
                where = run_dir / TRAIN_OUT if folder_log.file is not None else "the job's output above"
                code, line = 1, f"{prog}: {type(err).__name__}: {one_line(err)} (traceback in {where})"
                print(line, file=sys.stderr)
        if code:
            record_failure(hc.sweep.dir, hc.job.num, line)  # read back by the launching process (cli/sweep.py)
        if (code or dry_run()) and run_dir.is_dir() and not any(run_dir.iterdir()):
            run_dir.rmdir()  # the folder Hydra made for the job, left as it was
        return
    if not str(cfg.run_dir or "").strip():  # Path("") is the current directory: refused before any folder is held
        print("astg-train: run_dir: must name a folder, got ''", file=sys.stderr)
        sys.exit(2)
    code, _ = _train(cfg, Path(cfg.run_dir), overrides, "astg-train")  # the trainer makes its folder itself
    if code:
        sys.exit(code)  # SystemExit passes through Hydra


BASIC_LAUNCHER = "hydra._internal.core_plugins.basic_launcher.BasicLauncher"


def ignored_launcher_keys(launcher, multirun: bool) -> str | None:
    """Why the launcher the user chose would be silently ignored, or None: a launcher other than the basic
    one without ``-m`` (a single run runs here), or keys added to the basic launcher, which takes none."""
    target = launcher.get("_target_", BASIC_LAUNCHER)
    if not multirun and target != BASIC_LAUNCHER:
        name = target.rsplit(".", 1)[-1]
        return (f"hydra/launcher: the {name} runs the jobs of a sweep, and this is a single run, which would run "
                f"here; add -m (a sweep of one job is fine) or drop the launcher")
    extra = sorted(key for key in launcher if key != "_target_")
    if target == BASIC_LAUNCHER and extra:
        return (f"hydra.launcher.{extra[0]}: the basic launcher (this machine, one job after another) takes no "
                f"keys; {', '.join(extra)} would be ignored (hydra/launcher=slurm takes partition, timeout_min, ...)")
    return None


EXIT_INTERRUPTED = 130  # the shell's code for a run ended by Ctrl-C (SIGINT)
_LAUNCHING_PID = [0]  # the process that ran main(); a job elsewhere runs in a launcher's worker
_STOPPED_BY = [0]  # in a launcher's worker: the signal that stopped its sweep's job


def _train(cfg: DictConfig, run_dir: Path, overrides: list[str], prog: str,
           job_log: FolderLog | None = None) -> tuple[int, str]:
    """Trains one run (or, under ``--dry-run``, says what it would do): (0, "") or (exit code, the
    one-line error it printed on stderr). A sweep job (``job_log``: its train.out) continues its folder
    if that holds the job's own run (a requeued job, a sweep run again; ``sweep_job_resume``), with the
    job's ``keep_last``."""
    if job_log is not None and os.getpid() != _LAUNCHING_PID[0]:
        idle_worker_stops_on_sigterm()  # a launcher's worker: a SIGTERM between its jobs saves nothing, kills nothing
    if _STOPPED_BY[0] and job_log is not None:  # this worker's sweep was stopped: its queued jobs stay undone
        return 128 + _STOPPED_BY[0], f"{prog}: not started (the sweep was stopped)"
    try:
        if job_log is not None:
            raw = OmegaConf.to_container(cfg, resolve=True)
            resume = sweep_job_resume(raw, run_dir)
            if resume is not None:
                cfg = OmegaConf.create({**raw, "resume": resume})
                overrides = [f"resume={resume}", f"keep_last={str(raw['keep_last']).lower()}"]
        if dry_run():
            print(planned(cfg, run_dir, overrides), flush=True)
        else:
            if job_log is not None:
                job_log.own()
            check_runnable(cfg, run_dir, overrides)  # bad input refused before torch is imported
            trainer()(cfg, run_dir, overrides)
        return 0, ""
    except KeyboardInterrupt:  # the state on disk is exact: say where it stands, in one line
        code, line = EXIT_INTERRUPTED, f"{prog}: interrupted; {interrupted_at(run_dir)}"
    except Preempted as err:  # a cluster's signal: the state is saved; then the signal's own handler runs
        print(f"{prog}: {err}; {interrupted_at(run_dir)}", file=sys.stderr, flush=True)
        code = hand_on(err)  # submitit's handler requeues the job (and exits); by default 128 + signal
        if job_log is None or os.getpid() == _LAUNCHING_PID[0]:
            sys.exit(code)
        _STOPPED_BY[0] = err.signum  # a launcher's worker (joblib's): no further job of the stopped sweep
        mark_saved()
        return code, f"{prog}: {err}"
    except (*KNOWN_ERRORS, OSError, OmegaConfBaseException) as err:
        code, line = EXIT_BAD_INPUT, f"{prog}: {one_line(err)}"
    print(line, file=sys.stderr)
    return code, line


class _Copy:
    """A text stream that writes to the process's own and keeps a copy for a :class:`FolderLog`."""

    def __init__(self, stream, log: "FolderLog") -> None:
        self.stream, self.log = stream, log

    def write(self, text: str) -> int:
        self.log.add(text)
        return self.stream.write(text)

    def flush(self) -> None:
        self.stream.flush()

    def isatty(self) -> bool:
        return self.stream.isatty()

    def __getattr__(self, name: str):  # fileno, encoding, buffer, ...: the process's own stream's
        return getattr(self.stream, name)


class FolderLog:
    """A sweep job's ``train.out``: what the process prints (stdout and stderr), appended to the run
    folder once the folder is the job's — :meth:`own` called (the folder holds no other run) and its
    config.yaml written — so that a refused job or one that fails before its run starts leaves every
    folder as it was. Until then the text is held back."""

    def __init__(self, run_dir: Path) -> None:
        self.run_dir, self.owned, self.held, self.file = run_dir, False, [], None

    def own(self) -> None:
        self.owned = True

    def add(self, text: str) -> None:
        self.held.append(text)
        if self.file is None and self.owned and (self.run_dir / CONFIG).exists():
            self.file = open(self.run_dir / TRAIN_OUT, "a", buffering=1)
        if self.file is not None:
            self.file.write("".join(self.held))
            self.held.clear()

    @contextmanager
    def copying(self) -> Iterator["FolderLog"]:
        out, err = sys.stdout, sys.stderr
        sys.stdout, sys.stderr = _Copy(out, self), _Copy(err, self)
        try:
            yield self
        finally:
            sys.stdout, sys.stderr = out, err
            self.add("")  # the last lines, held until the run had written its config
            if self.file is not None:
                self.file.close()


def check_runnable(cfg: DictConfig, run_dir: Path, overrides: list[str]) -> None:
    """What the trainer refuses before it touches the run folder, checked without importing it (no
    torch), so that a bad key or value ends in one line in about a second: a folder another astg-train
    holds, the config of a fresh run (and whether the folder already holds one), or a resume's extra
    overrides and its config.yaml. The trainer checks all of it again once it holds the folder."""
    holder = folder_holder(run_dir)
    if holder is not None:
        raise in_use(run_dir, holder)
    if not cfg.resume:
        check_no_environment_reads(OmegaConf.to_container(cfg, resolve=False))
    check_run(OmegaConf.to_container(cfg, resolve=True), run_dir, overrides)


def trainer():
    """:func:`astg_rl.learning.train.train`, imported once the run is checked (torch, TensorDict,
    TorchRL), with TorchRL's INFO lines left out (its import resets its logger's level)."""
    from astg_rl.learning.train import train

    quiet_torchrl()
    return train


def planned(cfg: DictConfig, run_dir: Path, overrides: list[str]) -> str:
    """What ``astg-train`` would do with a run, in one line; checks the config and the folder as the
    run would (ConfigError, CheckpointError) and writes nothing. A folder another astg-train holds now is
    said so: a run started now would be refused (the line says how far the folder's checkpoint is)."""
    _, _, state = prepare_run(OmegaConf.to_container(cfg, resolve=True), run_dir, overrides)
    holder = folder_holder(run_dir)
    if holder is not None:
        at = checkpoint_at(state) if state is not None else "no checkpoint yet"
        return (f"run folder {run_dir}: in use by another astg-train (pid {holder}; its checkpoint: {at}); "
                f"a run started now would be refused")
    if not cfg.resume:
        return f"run folder {run_dir}: would start a fresh run"
    if (run_dir / SUMMARY).exists():
        return f"run folder {run_dir}: finished ({SUMMARY} is there); nothing to do"
    if state is None:
        return f"run folder {run_dir}: would start again (no checkpoint yet)"
    return f"run folder {run_dir}: would resume at {checkpoint_at(state)}"


def checkpoint_at(state: dict) -> str:
    """Where a checkpoint (``load_checkpoint``'s dict) stands: "imitation" while a run that imitates has
    not finished its imitation phase, else "RL episode N" (a run without imitation, such as SG-DQN's,
    is in RL from its first episode)."""
    alg, counters = state.get("config", {}).get("algorithm", {}), state["counters"]
    imitates = starts_with_imitation(alg.get("imitation", True), alg.get("il_episodes", 1))
    return "imitation" if imitates and not counters.get("il_done") else f"RL episode {counters['episodes']}"


def interrupted_at(run_dir: Path) -> str:
    """Where an interrupted run can continue from: its last checkpoint's episode and the command."""
    from astg_rl.checkpoint import CheckpointError, load_checkpoint

    if not (run_dir / CONFIG).exists():
        return "nothing was written"
    resume = f"astg-train resume={run_dir}"
    try:
        state = load_checkpoint(run_dir / LAST) if (run_dir / LAST).exists() else None
    except CheckpointError:
        state = None
    if state is None:
        return f"no checkpoint yet; {resume} starts it again"
    return f"the last checkpoint is at {checkpoint_at(state)}; continue exactly with {resume}"


def hydra_error_line(err: BaseException) -> str:
    """Hydra's (or OmegaConf's) multi-line report of a bad override as one ``key: problem`` line."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    cause = err.__cause__ if err.__cause__ is not None else err.__context__
    cause_line = next((line.strip() for line in str(cause).splitlines() if line.strip()), "") if cause else ""
    first = lines[0] if lines else type(err).__name__
    if isinstance(err, OverrideParseException):
        return f"{err.override}: not a valid override ({first})"
    match = re.match(r"Could not override '([^']+)'", first)
    if match:
        key = match.group(1)
        hint = f"; to add a key use +{key}=..." if "not in struct" in cause_line else ""
        return f"{key}: {cause_line or 'cannot be overridden'}{hint}"
    match = re.search(r"Could not find '([^']+)'", first)
    if match:
        listed = lines[1:lines.index("Config search path:")] if "Config search path:" in lines else lines[1:]
        options = [line for line in listed if not line.startswith("Available")]
        group, _, name = match.group(1).rpartition("/")  # model/sarll, hydra/launcher/slurmm
        return f"{group}={name}: no such config; available: {', '.join(options)}"
    match = re.match(r"Error locating target '([^']+)'", first)
    if match:  # a _target_ (a callback, a launcher) that does not import: its own reason, not Hydra's env hint
        root = cause
        while root is not None and (root.__cause__ or root.__context__) is not None:
            root = root.__cause__ or root.__context__
        reason = next((line.strip() for line in str(root).splitlines() if line.strip()), "") if root else ""
        return f"_target_ {match.group(1)!r} cannot be imported ({reason or cause_line or 'unknown reason'})"
    return first if cause_line in ("", first) else f"{first} ({cause_line})"


def main() -> None:
    """Console entry point (``astg-train``). Torch is imported only to train (each run sets its threads,
    ``threads``, default 1); a check, a dry run or a refusal loads none of it."""
    os.environ["HYDRA_FULL_ERROR"] = "1"  # let Hydra's own errors reach us, to report them in one line
    if "--dry-run" in sys.argv[1:]:  # not Hydra's: each job (or the one run) prints its plan and trains nothing
        sys.argv.remove("--dry-run")
        os.environ[DRY_RUN] = "1"  # jobs on other processes (joblib, submitit, Ray) inherit it
    _LAUNCHING_PID[0] = os.getpid()
    if {"-m", "--multirun"} & set(sys.argv[1:]):
        stop_jobs_on_sigterm()
    try:
        _hydra_main()
        report = last_report()
        failed = report.failed if report else {}
        if failed:  # a job on another launcher printed its line into its own log: repeat it here
            for line in failed.values() if not report.lines_shown else ():
                print(line, file=sys.stderr)
            print(f"astg-train: {len(failed)} job(s) of the sweep failed: {sorted(failed)}", file=sys.stderr)
            sys.exit(2)
    except (HydraException, OmegaConfBaseException) as err:
        print(f"astg-train: {hydra_error_line(err)}", file=sys.stderr)
        sys.exit(2)
    except OSError as err:  # e.g. Hydra creating a sweep folder where none can be made
        print(f"astg-train: {one_line(err)}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
