"""The run folder: a fresh run writes its resolved config; a resumed run reads it and its checkpoints.

A run folder describes itself: ``config.yaml`` (the resolved config), ``command.txt`` (the
``astg-train`` command that started it), ``provenance.log`` (one line per start and resume: the
code's commit, torch, the machine's load), ``last.pt`` (everything a resume needs), ``best.pt`` (the
best validated weights), ``log.csv`` and ``summary.json``.

Nothing is written before everything has been checked: :func:`prepare_run` validates the config, the
folder and (on resume) every checkpoint without writing; :func:`start_run` writes ``config.yaml``
once the trainer has built its components. So a bad config, a folder that holds another run or a
corrupt checkpoint leaves the folder byte for byte as it was.
"""

from __future__ import annotations

import os
import re
import subprocess
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator, Mapping

import yaml
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from astg_rl.checkpoint import load_checkpoint, save_checkpoint
from astg_rl.config import ConfigError, import_plugins
from astg_rl.io import TEMP_PREFIX, WriteError, atomic_write, ensure_writable, first_line
from astg_rl.learning.algorithms import target_period
from astg_rl.learning.config import TrainConfig, defaulted_keys, leaves, train_config
from astg_rl.run_files import (
    BEST, COMMAND, CONFIG, KEYS_ADDED, LAST, LOCK, PROVENANCE, RUN_FILES, SUMMARY, is_better,
)


@contextmanager
def hold_run_folder(run_dir: Path) -> Iterator[None]:
    """Holds ``run_dir`` for this process: one writer per run folder.

    An OS lock (``flock``) on ``run_dir/.astg-train.lock`` is taken before anything is checked or
    written; the kernel releases it when the process ends, however it ends (kill -9 leaves no stale
    lock). A second ``astg-train`` on the same folder, fresh or resumed, raises ConfigError at once and
    touches nothing. The holder first removes the ``.astg-tmp-*`` files that a writer of this library
    killed mid-write left (its atomic writes go through them), and no other file. The lock file goes when the holder is done, and so do the folders
    made for it if nothing else was written into them.
    """
    import fcntl

    run_dir = Path(run_dir)
    made, parent = [], run_dir.resolve()
    while not parent.exists():
        made.append(parent)
        parent = parent.parent
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        fd = os.open(run_dir / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as err:
        raise WriteError(f"{str(run_dir)!r} is not writable ({err.strerror or err})") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        if os.fstat(fd).st_ino != os.stat(run_dir / LOCK).st_ino:  # its holder removed it as we opened it
            raise BlockingIOError
    except OSError:
        holder = _written_pid(fd)
        os.close(fd)
        raise in_use(run_dir, holder) from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, str(os.getpid()).encode(), 0)
    for stale in run_dir.glob(f"{TEMP_PREFIX}*"):  # half-written files of our writer killed mid-write, ours alone
        stale.unlink(missing_ok=True)
    try:
        yield
    finally:
        (run_dir / LOCK).unlink(missing_ok=True)
        os.close(fd)  # releases the lock
        for folder in made:  # deepest first, while empty
            try:
                folder.rmdir()
            except OSError:
                break


def _written_pid(fd: int) -> str:
    """The pid a holder wrote into the lock file open at ``fd``, or "?" while it has written none yet."""
    return os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"


def in_use(run_dir: Path, holder: str) -> ConfigError:
    """The refusal of a folder that another astg-train (pid ``holder``) holds."""
    return ConfigError(f"run_dir: {str(run_dir)!r} is in use by another astg-train (pid {holder}); wait for it to "
                       f"end or use another run_dir")


def folder_holder(run_dir: Path) -> str | None:
    """The pid of the ``astg-train`` that holds ``run_dir`` now (:func:`hold_run_folder`), "?" if it wrote
    none yet, or None when no process holds it (a dry run's question). It creates nothing; to ask, it
    takes a shared lock for an instant, so an ``astg-train`` starting on the folder in that instant
    would be refused as if the folder were held."""
    import fcntl

    try:
        fd = os.open(Path(run_dir) / LOCK, os.O_RDONLY)
    except OSError:  # no lock file: nobody holds the folder
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)  # only fails while a holder has its exclusive lock
    except OSError:
        return _written_pid(fd)
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def prepare_run(raw: Mapping[str, Any], run_dir: Path,
                overrides: list[str]) -> tuple[dict[str, Any], TrainConfig, dict | None]:
    """(resolved config mapping, typed config, last checkpoint or None) for ``run_dir``; writes nothing.

    ``raw`` is the resolved config. A fresh run validates it and refuses a folder that holds run
    files; a resume (``raw["resume"]`` set) takes the config from the folder — but for
    :data:`RESUME_MAY_SET`: ``device=`` may name the resuming machine's device (results then differ by
    float rounding), ``keep_last=`` what becomes of last.pt at the end — loads ``last.pt`` when it
    exists and checks ``best.pt``. The checks before the checkpoints are :func:`check_run`'s.
    """
    resolved, cfg = check_run(raw, run_dir, overrides)
    if not raw.get("resume"):
        return resolved, cfg, None
    state = load_checkpoint(run_dir / LAST, expect=resolved) if (run_dir / LAST).exists() else None
    if state is not None:
        from astg_rl.learning.run_state import check_resume_state  # torch: a checkpoint is read anyway

        check_resume_state(state, run_dir / LAST)
    if (run_dir / BEST).exists():
        load_checkpoint(run_dir / BEST, expect=resolved)  # the final test needs it: fail now, not then
    return resolved, cfg, state


def check_run(raw: Mapping[str, Any], run_dir: Path, overrides: list[str]) -> tuple[dict[str, Any], TrainConfig]:
    """(resolved config mapping, typed config) for ``run_dir``: every check of :func:`prepare_run` but
    the checkpoints', so without torch (``astg-train`` runs it before it imports the trainer, and a bad
    key or value is refused in about a second). ConfigError naming the key or the folder."""
    if raw.get("resume"):
        extra = [o for o in overrides if not o.startswith(("resume=", *(f"{key}=" for key in RESUME_MAY_SET)))]
        if extra:
            raise ConfigError(f"resume: a resumed run takes its config from its folder (all but "
                              f"{', '.join(f'{key}=' for key in RESUME_MAY_SET)}); drop {extra}")
        resolved = read_config(run_dir)
        import_plugins(tuple(raw.get("plugins") or ()))  # the user's, named with resume=
        for key in RESUME_MAY_SET:  # e.g. continue on another machine's device
            if any(o.startswith(f"{key}=") for o in overrides) and key != "plugins":
                resolved = {**resolved, key: raw[key]}
        cfg = train_config(resolved, named=False)
        newer = defaulted_keys(resolved, cfg)
        if newer:  # today's default would change the run silently (e.g. Adam-era runs and il_optimizer)
            raise ConfigError(f"resume: {str(run_dir / CONFIG)!r} has no {', '.join(newer)} (newer than the run); "
                              f"add each with the value the run was trained with")
        ensure_writable(str(run_dir))
        return resolved, cfg
    resolved = {**raw, "resume": None}
    cfg = train_config(resolved)
    held = [name for name in RUN_FILES if (run_dir / name).exists()]
    if held:
        raise ConfigError(f"run_dir: {str(run_dir)!r} already holds a run ({', '.join(held)}); "
                          f"use resume={run_dir} to continue it, or another run_dir")
    ensure_writable(str(run_dir))
    return resolved, cfg


def read_config(run_dir: Path) -> dict[str, Any]:
    """The resolved config saved in a run folder, or ConfigError saying why it cannot be read."""
    saved = run_dir / CONFIG
    if not saved.is_file():
        raise ConfigError(f"resume: {str(run_dir)!r} is not a run folder (no config.yaml)")
    try:
        if saved.stat().st_size > MAX_CONFIG_BYTES:
            raise ConfigError(f"resume: {str(saved)!r} is {saved.stat().st_size} bytes, more than a run config "
                              f"({MAX_CONFIG_BYTES}); refused")
        text = saved.read_text()
        if any(isinstance(event, yaml.AliasEvent) for event in yaml.parse(text, Loader=yaml.SafeLoader)):
            raise ConfigError(f"resume: {str(saved)!r} uses YAML aliases (*name); a run config holds plain values")
        raw = OmegaConf.create(text)
        resolver = _resolver_call(OmegaConf.to_container(raw, resolve=False))
        if resolver is not None:  # e.g. ${oc.env:SECRET}: it would be resolved and stored in last.pt
            raise ConfigError(f"resume: {str(saved)!r} key {resolver[0]!r} calls a resolver ({resolver[1]}); a run "
                              f"config holds plain values")
        data = OmegaConf.to_container(raw, resolve=True)
    except (OmegaConfBaseException, yaml.YAMLError, UnicodeDecodeError) as err:
        raise ConfigError(f"resume: {str(saved)!r} is not a readable config "
                          f"({first_line(err)})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"resume: {str(saved)!r} is not a config mapping")
    return data


# keys a sweep job's folder may hold with another value and still be the job's own run
NOT_THE_RUN = ("run_dir", "resume", "progress", "keep_last")
# keys whose values may differ while the run is the same: {key: its effect, read from a config's flat keys}
SAME_RUN_WHEN = {  # a floor of target copies that a run's own schedule already meets changes nothing
    "algorithm.min_target_copies": lambda get: target_period(
        get("algorithm.target_update_episodes"), get("algorithm.rl_episodes"), get("algorithm.min_target_copies")),
}
RESUME_MAY_SET = ("device", "keep_last", "plugins")  # overrides a resume takes beside resume= (plugins: the
# user names the code the folder's run needs; a folder never imports it)


def sweep_job_resume(raw: Mapping[str, Any], run_dir: Path) -> str | None:
    """What a sweep job (``astg-train -m``) does with its folder: None to start afresh (no config.yaml
    yet), or the folder to resume when it holds the job's own run (its config.yaml equals the job's
    config but for :data:`NOT_THE_RUN`): a requeued SLURM job, or a sweep run again into its folder,
    continues it (a finished one has nothing to do). A folder of another config is refused (ConfigError).
    A key newer than the folder's run (:data:`astg_rl.run_files.KEYS_ADDED`) counts at the value the run had
    without it, its default."""
    if not (run_dir / CONFIG).exists():
        return None
    saved = read_config(run_dir)
    theirs, ours = leaves(saved), leaves(raw)

    def theirs_at(key: str) -> Any:  # a key newer than the run: the value the run had
        return theirs[key] if key in theirs or key not in KEYS_ADDED else KEYS_ADDED[key]

    def ours_at(key: str) -> Any:
        return list(ours[key]) if isinstance(ours.get(key), tuple) else ours.get(key)

    def same_effect(key: str) -> bool:  # another value, the same run (SAME_RUN_WHEN)
        effect = SAME_RUN_WHEN.get(key)
        try:
            return effect is not None and effect(theirs_at) == effect(ours_at)
        except (TypeError, ZeroDivisionError):  # a value the effect cannot read: they differ
            return False

    differ = sorted(key for key in set(theirs) | set(ours) if key.split(".")[0] not in NOT_THE_RUN
                    and theirs_at(key) != ours_at(key) and not same_effect(key))
    if differ:
        shown = ", ".join(differ[:4]) + (f" and {len(differ) - 4} more" if len(differ) > 4 else "")
        raise ConfigError(f"run_dir: {str(run_dir)!r} holds a run of another config ({shown} differ); move it "
                          f"away or sweep into another hydra.sweep.dir")
    import_plugins(tuple(raw.get("plugins") or ()))  # the job's own (its config is the user's), equal to the folder's
    train_config(saved, named=False)  # the folder's config must be one a run can take
    return str(run_dir)


MAX_CONFIG_BYTES = 1 << 20  # a run's config.yaml is a few kB
_RESOLVER = re.compile(r"\$\{\s*[\w.]+\s*:")  # ${name:...}, a resolver call (oc.env, oc.decode, ...)


_READS_ENVIRONMENT = re.compile(r"\$\{\s*oc\.env\s*:")  # ${oc.env:NAME}: a value from the environment


def check_no_environment_reads(config: Any) -> None:
    """Refuses, naming the key, a fresh run's config (unresolved) whose value reads the environment
    (``${oc.env:...}``): it would be resolved and written into config.yaml, command.txt and every
    checkpoint, which get committed and shared (a token in ``logger.project``, say)."""
    found = _resolver_call(config, pattern=_READS_ENVIRONMENT)
    if found is not None:
        raise ConfigError(f"{found[0]}: {found[1]} reads the environment, and a run writes its config into its "
                          f"folder (config.yaml, command.txt, last.pt); give the value itself (wandb takes its "
                          f"key from WANDB_API_KEY)")


def _resolver_call(node: Any, path: str = "", pattern: re.Pattern = _RESOLVER) -> tuple[str, str] | None:
    """(dotted key, the value) of the first string value of a config that calls a resolver (one that
    ``pattern`` matches), or None."""
    if isinstance(node, Mapping):
        for key, value in node.items():
            found = _resolver_call(value, f"{path}{key}." if isinstance(value, (Mapping, list)) else f"{path}{key}", pattern)
            if found:
                return found
    elif isinstance(node, list):
        for i, value in enumerate(node):
            found = _resolver_call(value, f"{path}{i}", pattern)
            if found:
                return found
    elif isinstance(node, str) and pattern.search(node):
        return path.rstrip("."), node
    return None


@contextmanager
def start_run(run_dir: Path, resolved: Mapping[str, Any], fresh: bool, command: str | None = None) -> Iterator[None]:
    """Writes ``config.yaml`` (the first file of its folder) and ``command.txt`` (when the run was
    started from the command line) of a fresh run; if the block fails (the logger cannot start), a
    fresh run's folder is taken back to what it was."""
    existed = run_dir.is_dir()
    if fresh:
        atomic_write(str(run_dir / CONFIG), lambda p: OmegaConf.save(OmegaConf.create(dict(resolved)), p))
        if command is not None:
            atomic_write(str(run_dir / COMMAND), lambda p: Path(p).write_text(command + "\n"))
    try:
        yield
    except BaseException:
        if fresh:
            (run_dir / COMMAND).unlink(missing_ok=True)
            (run_dir / PROVENANCE).unlink(missing_ok=True)
            (run_dir / CONFIG).unlink(missing_ok=True)
            if not existed and run_dir.is_dir() and not any(run_dir.iterdir()):
                run_dir.rmdir()
        raise


def code_commit() -> str:
    """``<commit>[+dirty] src=<tree>``: the git commit of the code that runs (``+dirty`` when tracked
    files differ from it) and the tree of the package ``src/astg_rl`` (the code itself, which a rewritten history
    keeps, e.g. launch/commit_state.sh rebuilding the commits above a state commit); ``unknown``
    outside a git checkout (an installed wheel)."""
    package = Path(__file__).resolve().parents[1]  # src/astg_rl

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(package), *args], capture_output=True, text=True, timeout=10,
                              check=True).stdout.strip()
    try:
        commit = git("rev-parse", "HEAD")
        tree = git("rev-parse", f"HEAD:{git('rev-parse', '--show-prefix')}")[:12]
        dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"{commit}{'+dirty' if dirty else ''} src={tree}"


def provenance_line(what: str, episodes: int) -> str:
    """``<UTC time> <start|resume> episode=<N> commit=<sha> torch=<version> load=<1-min load>/<cores>``."""
    import torch

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    stamp = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    return (f"{stamp} {what} episode={episodes} commit={code_commit()} torch={torch.__version__} "
            f"load={load:.2f}/{os.cpu_count()}")


def record_provenance(run_dir: Path, what: str, episodes: int) -> None:
    """Appends one :func:`provenance_line` to the run's ``provenance.log`` (rewritten atomically)."""
    path = run_dir / PROVENANCE
    before = path.read_text() if path.exists() else ""
    line = provenance_line(what, episodes)
    atomic_write(str(path), lambda p: Path(p).write_text(before + line + "\n"))


def save_if_better(run_dir: Path, resolved: Mapping[str, Any], weights, metrics: dict[str, float],
                   best: dict[str, float] | None, episode: int) -> dict[str, float] | None:
    """Writes best.pt when a validation beats the best so far (SPEC §2: success first, then the
    discounted return); returns the best validation's metrics."""
    if not is_better(metrics, best):
        return best
    best = {**metrics, "episode": episode}
    save_checkpoint(run_dir / BEST, {"config": dict(resolved), "model": weights.state_dict(), "best": best})
    return best


def read_summary(run_dir: Path) -> dict[str, Any]:
    """The ``summary.json`` of a finished run (ConfigError naming it when it is not readable JSON)."""
    import json

    path = run_dir / SUMMARY
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ConfigError(f"resume: {str(path)!r} is not a readable summary ({first_line(err)})") from None


def load_best_weights(run_dir: Path, resolved: Mapping[str, Any]) -> dict | None:
    """The state dict of best.pt, or None before any validation."""
    path = run_dir / BEST
    return load_checkpoint(path, expect=dict(resolved))["model"] if path.exists() else None
