"""Runs that never lie: every key checked up front, run folders never damaged, file-system failures
and untrusted checkpoints reported in one line (issue: keys, folders, file system, checkpoints)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import yaml
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

import astg_rl.io as io
from astg_rl.checkpoint import FORMAT, CheckpointError, load_checkpoint, save_checkpoint
from astg_rl.cli.eval import main as eval_main
from astg_rl.config import CONFIG_DIR, ConfigError
from astg_rl.io import WriteError
from astg_rl.learning.config import defaulted_keys, train_config
from astg_rl.learning.train import train

pytestmark = pytest.mark.fault_injection  # docs/reliability.md's promises: pytest -m fault_injection

TRAIN = [sys.executable, "-c", "from astg_rl.cli.train import main; main()"]
ENV = {**os.environ, "WANDB_MODE": "disabled"}
REPO = Path(__file__).resolve().parents[1]


def compose_cfg(*overrides):
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        return compose("train", overrides=["experiment=smoke", *overrides])


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("done") / "run"
    train(compose_cfg("model=rgl", "algorithm.rl_episodes=4", f"run_dir={run_dir}"), run_dir)
    return run_dir


# ------------------------------------------------------------------ keys
@pytest.mark.slow
@pytest.mark.parametrize("override,message", [
    ("+algorithm.il_episode=20", "algorithm.il_episode: unknown key"),
    ("+eval.episode=3", "eval.episode: unknown key"),
    ("+collector.worker=3", "collector.worker: unknown key"),
    ("+foo=1", "foo: unknown key"),
    ("seed=abc", "seed: must be an integer"),
    ("seed=1.5", "seed: must be an integer"),
    ("threads=0", "threads: must be an integer >= 1"),
    ("algorithm.gamma=abc", "algorithm.gamma: must be a number"),
    ("algorithm.gamma=2", "algorithm.gamma: must lie in (0, 1]"),
    ("algorithm.lr=-1", "algorithm.lr: must be a positive number"),
    ("algorithm.il_safety_space=abc", "algorithm.il_safety_space: must be a number"),
    ("algorithm.imitation=maybe", "algorithm.imitation: must be true or false"),
    ("eval.seed=abc", "eval.seed: must be an integer"),
    ("env.action_mode=continuous", "env.action_mode: training needs discrete actions"),
    ("logger.mode=sometimes", "logger.mode: unknown wandb mode"),
])
def test_every_key_is_checked_before_anything_is_written(override, message, tmp_path):
    run_dir = tmp_path / "run"
    with pytest.raises(ConfigError) as err:
        train(compose_cfg("model=sarl", override, f"run_dir={run_dir}"), run_dir)
    assert str(err.value).startswith(message) and "\n" not in str(err.value)
    assert not run_dir.exists()


@pytest.mark.slow
@pytest.mark.parametrize("override,message", [
    ("model.spatial_layr=gat", "astg-train: model.spatial_layr: Key 'spatial_layr' is not in struct"),
    ("model=astgg", "astg-train: model=astgg: no such config; available: astg,"),
    ("seed=[", "astg-train: seed=[: not a valid override"),
])
def test_hydra_errors_are_one_line(override, message, tmp_path):
    out = subprocess.run([*TRAIN, "experiment=smoke", f"run_dir={tmp_path / 'run'}", override], env=ENV,
                         capture_output=True, text=True, timeout=120)
    lines = [line for line in out.stderr.splitlines() if line.strip() and "Warning" not in line]
    assert out.returncode == 2 and len(lines) == 1 and lines[0].startswith(message), out.stderr
    assert not (tmp_path / "run").exists()


# ------------------------------------------------------------------ run folders
@pytest.mark.slow
def test_a_fresh_run_refuses_a_folder_with_run_files_even_without_last_pt(finished_run, tmp_path):
    folder = tmp_path / "old"
    folder.mkdir()
    for name in ("best.pt", "log.csv", "summary.json"):
        (folder / name).write_bytes((finished_run / name).read_bytes())
    before = snapshot(folder)
    with pytest.raises(ConfigError, match="already holds a run .*best.pt, log.csv, summary.json"):
        train(compose_cfg("model=rgl", f"run_dir={folder}"), folder)
    assert snapshot(folder) == before


def test_a_failed_resume_leaves_the_folder_byte_for_byte(finished_run, tmp_path):
    folder = tmp_path / "copy"
    folder.mkdir()
    for p in finished_run.iterdir():
        (folder / p.name).write_bytes(p.read_bytes())
    best = (folder / "best.pt").read_bytes()
    (folder / "best.pt").write_bytes(best[: len(best) // 3])  # truncated
    before = snapshot(folder)
    with pytest.raises(CheckpointError, match="best.pt.*corrupt"):
        train(compose_cfg(f"resume={folder}"), folder, [f"resume={folder}"])
    assert snapshot(folder) == before  # log.csv still holds its eval/test rows


def test_a_resume_refuses_a_config_yaml_older_than_a_key(finished_run, tmp_path):
    """A config.yaml written before a key existed (e.g. Adam-era runs, before algorithm.il_optimizer)
    would resume with today's default, another run than the one started: refused in one line, naming
    the keys; the folder is left as it was. With the key put back, nothing is missing."""
    folder = tmp_path / "older"
    folder.mkdir()
    for p in finished_run.iterdir():
        (folder / p.name).write_bytes(p.read_bytes())
    config = yaml.safe_load((folder / "config.yaml").read_text())
    used = config["algorithm"].pop("il_optimizer")
    (folder / "config.yaml").write_text(yaml.safe_dump(config))
    before = snapshot(folder)
    with pytest.raises(ConfigError) as err:
        train(compose_cfg(f"resume={folder}"), folder, [f"resume={folder}"])
    assert "has no algorithm.il_optimizer (newer than the run)" in str(err.value) and "\n" not in str(err.value)
    assert snapshot(folder) == before
    config["algorithm"]["il_optimizer"] = used
    (folder / "config.yaml").write_text(yaml.safe_dump(config))
    assert defaulted_keys(config, train_config(config)) == []


def test_a_run_trained_on_a_gpu_resumes_here_with_device_cpu(finished_run, tmp_path):
    """config.yaml says device: cuda (the run began on a GPU machine); this machine has none: with
    device=cpu the resume takes every other key from the folder, and nothing counts as missing."""
    from astg_rl.learning.run_folder import prepare_run

    if torch.cuda.is_available():
        pytest.skip("needs a machine without CUDA")
    folder = tmp_path / "from-gpu"
    folder.mkdir()
    for p in finished_run.iterdir():
        (folder / p.name).write_bytes(p.read_bytes())
    config = yaml.safe_load((folder / "config.yaml").read_text())
    (folder / "config.yaml").write_text(yaml.safe_dump({**config, "device": "cuda"}))
    raw = OmegaConf.to_container(compose_cfg(f"resume={folder}", "device=cpu"), resolve=True)
    resolved, cfg, _ = prepare_run(raw, folder, [f"resume={folder}", "device=cpu"])
    assert cfg.device == "cpu" and {**resolved, "device": "cuda"} == {**config, "device": "cuda"}


def test_a_config_that_fails_after_validation_writes_no_config_yaml(tmp_path):
    from astg_rl.envs.scenarios import PlacementError

    run_dir = tmp_path / "dense"
    with pytest.raises(PlacementError):  # valid keys, but a crowd that cannot be placed
        train(compose_cfg("model=rgl", "env.n_dynamic=40", "env.placement.max_world_tries=2",
                          "env.placement.max_tries=50", f"run_dir={run_dir}"), run_dir)
    assert not run_dir.exists()


@pytest.mark.slow
def test_a_garbage_config_yaml_is_one_line_on_resume(tmp_path):
    folder = tmp_path / "garbage"
    folder.mkdir()
    (folder / "config.yaml").write_text("seed: [unclosed\n  - : :")
    out = subprocess.run([*TRAIN, f"resume={folder}"], env=ENV, capture_output=True, text=True, timeout=120)
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert out.returncode == 2 and lines[-1].startswith("astg-train: resume:") and "not a readable config" in lines[-1]
    (folder / "config.yaml").write_text("- 1\n- 2\n")  # a list, not a mapping
    with pytest.raises(ConfigError, match="not a config mapping"):
        train(compose_cfg(f"resume={folder}"), folder, [f"resume={folder}"])


# ------------------------------------------------------------------ file system
@pytest.mark.slow
def test_an_unwritable_run_folder_is_one_line(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    out = subprocess.run([*TRAIN, "experiment=smoke", f"run_dir={blocker / 'run'}"], env=ENV, capture_output=True,
                         text=True, timeout=120)
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert out.returncode == 2 and len(lines) == 1 and "Not a directory" in lines[0], out.stderr
    with pytest.raises(WriteError, match="is not writable"):
        train(compose_cfg("model=rgl", f"run_dir={blocker / 'run'}"), blocker / "run")


def test_eval_checks_its_output_folder_before_evaluating(tmp_path, monkeypatch, capsys):
    import astg_rl.eval.suite as suite  # astg-eval imports the suite once its arguments are checked

    monkeypatch.setattr(suite, "evaluate", lambda *a, **k: pytest.fail("evaluated before checking --out"))
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert eval_main(["--episodes", "2", "--scenarios", "5", "--out", str(blocker / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("astg-eval:") and "is not writable" in err and "\n" not in err


def test_a_full_disk_is_one_line_and_keeps_the_previous_checkpoint(tmp_path, monkeypatch):
    path = tmp_path / "last.pt"
    save_checkpoint(path, {"model": {"w": torch.ones(3)}})
    before = path.read_bytes()

    def full_disk(obj, f, *args, **kwargs):
        Path(f).write_bytes(b"partial")
        raise RuntimeError("[enforce fail at inline_container.cc:672] . unexpected pos 64 vs 0")

    monkeypatch.setattr(torch, "save", full_disk)
    monkeypatch.setattr(io.shutil, "disk_usage", lambda folder: type("Usage", (), {"free": 0})())
    with pytest.raises(WriteError) as err:
        save_checkpoint(path, {"model": {"w": torch.zeros(3)}})
    assert "no space left on device" in str(err.value) and "previous file is intact" in str(err.value)
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["last.pt"]
    with pytest.raises(WriteError) as err:  # a first file: there is no previous one to speak of
        save_checkpoint(tmp_path / "best.pt", {"model": {"w": torch.zeros(3)}})
    assert str(err.value).endswith("could not be written (no space left on device)")


def test_a_fresh_run_on_a_full_disk_leaves_no_folder_behind(tmp_path, monkeypatch):
    import astg_rl.learning.run_folder as run_folder

    def full(path, write):
        raise io.write_error(path, OSError(28, "No space left on device"), intact=False)

    monkeypatch.setattr(run_folder, "atomic_write", full)
    run_dir = tmp_path / "runs" / "new"
    with pytest.raises(WriteError, match="could not be written"):
        train(compose_cfg("model=rgl", f"run_dir={run_dir}"), run_dir)
    assert not (tmp_path / "runs").exists()


# ------------------------------------------------------------------ untrusted checkpoints
class _RunsCode:
    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (Path.touch, (self.marker,))


def test_a_checkpoint_that_would_run_code_is_refused(tmp_path):
    marker, path = tmp_path / "ran", tmp_path / "evil.pt"
    torch.save({"format": 2, "model": {}, "payload": _RunsCode(marker)}, path)
    with pytest.raises(CheckpointError, match="objects other than tensors"):
        load_checkpoint(path)
    assert not marker.exists()


def test_the_checkpoints_a_run_writes_load_with_weights_only(finished_run):
    for name in ("last.pt", "best.pt"):
        state = torch.load(finished_run / name, weights_only=True)
        assert state["format"] == FORMAT and "model" in state


@pytest.mark.slow
def test_a_failed_job_of_a_sweep_ends_no_other_job(tmp_path):
    out = subprocess.run([*TRAIN, "-m", "experiment=smoke", "model=rgl", "threads=0,1", "eval.episodes=0",
                          "algorithm.rl_episodes=4", f"hydra.sweep.dir={tmp_path}"], env=ENV, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 2
    assert "astg-train: job 0 (" in out.stderr and "threads: must be an integer >= 1" in out.stderr
    assert (tmp_path / "1-rgl-s0" / "summary.json").exists() and not (tmp_path / "0-rgl-s0").exists()


@pytest.mark.slow
def test_a_users_own_empty_folder_survives_a_bad_config(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    out = subprocess.run([*TRAIN, "experiment=smoke", f"run_dir={mine}", "threads=0"], env=ENV,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and mine.is_dir()


def _copy(src: Path, dst: Path) -> Path:
    """A copy of a run killed during its final test (no summary.json): a resume checks and restores it
    all (a finished folder is left alone)."""
    dst.mkdir()
    for p in src.iterdir():
        if p.name != "summary.json":
            (dst / p.name).write_bytes(p.read_bytes())
    return dst


def test_a_checkpoint_part_that_does_not_fit_is_one_line_and_changes_nothing(finished_run, tmp_path):
    folder = _copy(finished_run, tmp_path / "misfit")
    state = torch.load(folder / "last.pt", weights_only=True)
    state["optim"]["param_groups"][0]["params"] = state["optim"]["param_groups"][0]["params"][:-1]
    save_checkpoint(folder / "last.pt", {k: v for k, v in state.items() if k != "format"})
    before = snapshot(folder)
    with pytest.raises(CheckpointError, match="its 'optim' does not fit this run"):
        train(compose_cfg(f"resume={folder}"), folder, [f"resume={folder}"])
    assert snapshot(folder) == before


def test_a_log_older_than_the_checkpoint_is_refused(finished_run, tmp_path):
    folder = _copy(finished_run, tmp_path / "oldlog")
    (folder / "log.csv").write_text("step,key,value,wall_s\n")
    before = snapshot(folder)
    with pytest.raises(CheckpointError, match="older than the checkpoint"):
        train(compose_cfg(f"resume={folder}"), folder, [f"resume={folder}"])
    assert snapshot(folder) == before


@pytest.mark.slow
def test_a_wandb_that_cannot_start_is_one_line_and_leaves_the_log(finished_run, tmp_path, monkeypatch):
    import wandb

    def refuse(**kwargs):
        raise RuntimeError("could not reach api.wandb.ai\nmore details")

    monkeypatch.setattr(wandb, "init", refuse)
    run_dir = tmp_path / "wb"
    with pytest.raises(ConfigError, match=r"logger: wandb could not start \(could not reach api.wandb.ai\)$"):
        train(compose_cfg("model=rgl", "logger=wandb", "algorithm.rl_episodes=4", f"run_dir={run_dir}"), run_dir)
    assert not run_dir.exists()  # config.yaml taken back too


# ------------------------------------------------------------------ one writer per folder
HOLD = """
import sys, time
from pathlib import Path
from astg_rl.learning.run_folder import hold_run_folder
with hold_run_folder(Path(sys.argv[1])):
    print("held", flush=True)
    time.sleep(120)
"""


@pytest.mark.slow
def test_a_second_process_on_a_held_run_folder_fails_at_once_and_touches_nothing(smoke_run, tmp_path):
    """Issue #19: two astg-train on one folder. The holder's OS lock makes the second fail in one line
    (fresh or resumed), leaving the folder as it was; kill -9 of the holder leaves no stale lock."""
    import signal

    folder = _finished_smoke_run(smoke_run, tmp_path)
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(folder)], env=ENV, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(ConfigError) as err:
            train(compose_cfg(f"resume={folder}"), folder, [f"resume={folder}"])
        assert str(err.value) == (f"run_dir: {str(folder)!r} is in use by another astg-train (pid {holder.pid}); "
                                  f"wait for it to end or use another run_dir")
        out = subprocess.run([*TRAIN, "experiment=smoke", f"run_dir={folder}"], env=ENV, capture_output=True,
                             text=True, timeout=120)
        lines = [line for line in out.stderr.splitlines() if line.strip()]
        assert out.returncode == 2 and len(lines) == 1 and "is in use by another astg-train" in lines[0], out.stderr
        dry = subprocess.run([*TRAIN, "--dry-run", f"resume={folder}"], env=ENV, capture_output=True, text=True,
                             timeout=120)  # the dry run says so rather than "would resume"
        assert dry.returncode == 0 and (f"run folder {folder}: in use by another astg-train (pid {holder.pid}; "
                                        f"its checkpoint: ") in dry.stdout, dry.stdout + dry.stderr[-2000:]
        after = {p.name: p.read_bytes() for p in folder.iterdir() if p.name != ".astg-train.lock"}
        assert after == before
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    with pytest.raises(ConfigError, match="already holds a run"):  # the lock is gone with its holder
        train(compose_cfg("experiment=smoke", f"run_dir={folder}"), folder)
    assert {p.name for p in folder.iterdir()} - {".astg-train.lock"} == set(before)


@pytest.mark.slow
@pytest.mark.parametrize("args,message", [
    (["experiment=quikstart"], "astg-train: experiment=quikstart: no such config; available: fast, quickstart, smoke"),
    (["experiment=smoke", "run_dir="], "astg-train: run_dir: must name a folder, got ''"),
])
def test_a_misspelled_experiment_or_an_empty_run_dir_is_one_line(args, message, tmp_path):
    """Issue #19 item 5: 'experiment=quikstart' used to start the full protocol silently, 'run_dir=' to
    write a whole run into the current directory; both exit 2 in one line and write nothing."""
    out = subprocess.run([*TRAIN, *args], env=ENV, capture_output=True, text=True, timeout=120, cwd=tmp_path)
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert out.returncode == 2 and lines == [message], out.stderr
    assert list(tmp_path.iterdir()) == []


def test_eval_refuses_a_safety_space_that_is_not_a_number(tmp_path, capsys):
    assert eval_main(["--baselines", "orca", "--safety-space", "nan", "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.strip() == "astg-eval: --safety-space: must be a non-negative number, got nan"


def test_an_empty_checkpoint_file_is_one_line(tmp_path):
    """Issue #19 item 6: a 0-byte .pt crashed the error handler itself (the first line of an empty message)."""
    empty = tmp_path / "best.pt"
    empty.write_bytes(b"")
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(empty)
    assert str(err.value).startswith(f"checkpoint {str(empty)!r} is corrupt or not a checkpoint (")
    assert "\n" not in str(err.value)


@pytest.mark.slow
def test_ctrl_c_is_one_line_saying_how_to_resume(tmp_path):
    """Issue #19 item 9: Ctrl-C printed a 63-line traceback; now one line with the checkpoint's episode.
    In CI the run went on for 300 s after the signal without a word: CI ran under `nohup ... &`, whose
    children start with SIGINT ignored. If the run does not end, its threads' stacks (faulthandler on
    SIGQUIT; SIGUSR1 is the trainer's) are in the failure message."""
    import signal
    import time

    run_dir = tmp_path / "run"
    wrapper = ("import faulthandler, signal; faulthandler.register(signal.SIGQUIT, all_threads=True); "
               "from astg_rl.cli.train import main; main()")
    err_path = tmp_path / "stderr.txt"
    with open(err_path, "w") as err_file:  # a file, not a pipe nobody reads while the run starts
        # a shell without job control starts background jobs with SIGINT ignored (CI under nohup ... &), and
        # a Python started so never raises KeyboardInterrupt: give the run the terminal's default
        proc = subprocess.Popen([sys.executable, "-c", wrapper, "experiment=smoke", "algorithm.rl_episodes=400",
                                 f"run_dir={run_dir}"], env=ENV, stdout=subprocess.DEVNULL, stderr=err_file, text=True,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        deadline = time.time() + 600  # minutes under load (CI beside two training runs)
        while time.time() < deadline and not (run_dir / "last.pt").exists() and proc.poll() is None:
            time.sleep(0.2)
        assert (run_dir / "last.pt").exists(), err_path.read_text()[-3000:]
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=300)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGQUIT)
            time.sleep(5)
            proc.kill()
            proc.wait()
            pytest.fail("the run did not end within 300 s of SIGINT; its stacks:\n" + err_path.read_text()[-6000:])
    err = err_path.read_text()
    lines = [line for line in err.splitlines() if line.strip() and "[torchrl]" not in line and "\r" not in line]
    assert proc.returncode == 130 and len(lines) == 1, err
    assert lines[0].startswith("astg-train: interrupted; the last checkpoint is at ")
    assert lines[0].endswith(f"continue exactly with astg-train resume={run_dir}")


def test_holding_a_folder_removes_only_its_own_half_written_files(tmp_path):
    from astg_rl.io import TEMP_PREFIX
    from astg_rl.learning.run_folder import hold_run_folder

    (tmp_path / f"{TEMP_PREFIX}abc123.pt").write_bytes(b"half")
    (tmp_path / ".tmp-users-own.txt").write_text("not ours")  # a name another program uses
    (tmp_path / "log.csv").write_text("step,key,value,wall_s\n")
    with hold_run_folder(tmp_path):
        assert not (tmp_path / f"{TEMP_PREFIX}abc123.pt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == [".tmp-users-own.txt", "log.csv"]


def test_a_refused_run_touches_nothing_in_its_folder(tmp_path):
    """A fresh run with an invalid value (seed=-1) is refused before the folder is held: the user's files,
    temporary-looking ones included, are all still there, and no lock or folder is made."""
    from astg_rl.io import TEMP_PREFIX

    mine = tmp_path / "mydir"
    mine.mkdir()
    (mine / f"{TEMP_PREFIX}keep.pt").write_bytes(b"x")
    (mine / ".tmp-notes.txt").write_text("mine")
    before = sorted(p.name for p in mine.iterdir())
    with pytest.raises(ConfigError, match="seed"):
        train(compose_cfg("experiment=smoke", "seed=-1", f"run_dir={mine}"), mine)
    assert sorted(p.name for p in mine.iterdir()) == before
    with pytest.raises(ConfigError, match="seed"):
        train(compose_cfg("experiment=smoke", "seed=-1", f"run_dir={tmp_path / 'new' / 'run'}"), tmp_path / "new" / "run")
    assert not (tmp_path / "new").exists()


@pytest.mark.slow
@pytest.mark.parametrize("args,message", [
    (["algorithm.lr=1e12", "algorithm.il_lr=1e12"], "astg-train: training diverged: the imitation loss is "),
    (["algorithm.lr=1e12"], "astg-train: training diverged: the RL loss is nan at update 2 (RL episode 0); "),
])
def test_a_diverging_run_stops_in_one_line_and_keeps_its_last_good_checkpoint(args, message, tmp_path):
    """Issue #19 item 3: lr 1e12 used to log NaN losses, write a best.pt of NaN weights and exit 0."""
    run_dir = tmp_path / "run"
    out = subprocess.run([*TRAIN, "experiment=smoke", *args, f"run_dir={run_dir}"], env=ENV, capture_output=True,
                         text=True, timeout=300)
    lines = [line for line in out.stderr.splitlines() if line.strip() and "[torchrl]" not in line]
    assert out.returncode == 2 and len(lines) == 1 and lines[0].startswith(message), out.stderr
    assert not (run_dir / "best.pt").exists() and not (run_dir / "summary.json").exists()
    if (run_dir / "last.pt").exists():  # the imitation checkpoint, before the first RL update: finite
        load_checkpoint(run_dir / "last.pt")


@pytest.mark.slow
def test_a_checkpoint_with_non_finite_weights_is_refused(smoke_run, tmp_path, capsys):
    from astg_rl.checkpoint import NonFiniteError

    run_dir = _finished_smoke_run(smoke_run, tmp_path)
    state = torch.load(run_dir / "best.pt", weights_only=True)
    name = next(iter(state["model"]))
    with pytest.raises(NonFiniteError, match="training diverged: weights"):
        save_checkpoint(run_dir / "bad.pt", {**state, "model": {**state["model"], name: state["model"][name] * float("nan")}})
    assert not (run_dir / "bad.pt").exists()
    state["model"][name] = state["model"][name] * float("nan")
    state.pop("digest")  # written by hand, as a diverged run of older code (no digest) left it
    torch.save(state, run_dir / "best.pt")
    with pytest.raises(CheckpointError, match="are not finite"):
        load_checkpoint(run_dir / "best.pt")
    assert eval_main([str(run_dir), "--scenarios", "5", "--episodes", "2", "--out", str(tmp_path / "o")]) == 2
    assert "are not finite (a diverged run); refused" in capsys.readouterr().err


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    """An ASTG smoke run, trained once for the tests that each damage their own copy of it."""
    folder = tmp_path_factory.mktemp("smoke") / "run"
    train(compose_cfg("eval.episodes=0", f"run_dir={folder}"), folder)
    return folder


def _finished_smoke_run(smoke_run: Path, tmp_path: Path) -> Path:
    """This test's own copy of :func:`smoke_run` in tmp_path/run."""
    return Path(shutil.copytree(smoke_run, tmp_path / "run"))


@pytest.mark.slow
def test_a_resume_refuses_environment_resolvers_and_yaml_aliases(smoke_run, tmp_path):
    """Issue #19 items 11 and 13: ${oc.env:NAME} in a config.yaml was resolved on resume (and the secret
    stored in last.pt); nested YAML aliases (an alias bomb) hung a resume at > 1 GB. Both are one line,
    and the folder stays as it was."""
    folder = _finished_smoke_run(smoke_run, tmp_path)
    config = folder / "config.yaml"
    text = config.read_text()
    config.write_text(text.replace("project: astg-rl", "project: ${oc.env:HOME}"))
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    with pytest.raises(ConfigError) as err:
        train(compose_cfg(f"resume={folder}"), folder, [f"resume={folder}"])
    assert str(err.value) == (f"resume: {str(config)!r} key 'logger.project' calls a resolver (${{oc.env:HOME}}); "
                              f"a run config holds plain values")
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
    config.write_text(text + bomb)
    with pytest.raises(ConfigError, match=r"uses YAML aliases \(\*name\); a run config holds plain values"):
        train(compose_cfg(f"resume={folder}"), folder, [f"resume={folder}"])
    config.write_text(text)
    assert {p.name: p.read_bytes() for p in folder.iterdir() if p.name != "config.yaml"} == \
        {k: v for k, v in before.items() if k != "config.yaml"}


@pytest.mark.slow
@pytest.mark.parametrize("edit,message", [
    (lambda s: s.pop("logger"), "no 'logger' entry; it cannot be resumed"),
    (lambda s: s["counters"].update(episodes="12"), "counters['episodes'] must be int, got str"),
    (lambda s: s["counters"].pop("il_done"), "no counters['il_done']; it cannot be resumed"),
    (lambda s: s.update(actor_rng=[1, 2]), "actor_rng must be Tensor, got list"),
])
def test_a_last_pt_that_cannot_be_resumed_is_refused_before_anything_is_written(edit, message, smoke_run, tmp_path):
    """Issue #19 item 2: a last.pt without its logger entry restarted log.csv (losing every row); wrong
    counter types failed with a traceback after log.csv had changed. The whole state is checked first."""
    folder = _finished_smoke_run(smoke_run, tmp_path)
    state = torch.load(folder / "last.pt", weights_only=True)
    edit(state)
    state.pop("digest")  # a file of older code (no digest), or one whose digest was forged with it
    torch.save(state, folder / "last.pt")
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    with pytest.raises(CheckpointError) as err:
        train(compose_cfg(f"resume={folder}"), folder, [f"resume={folder}"])
    assert str(err.value) == f"checkpoint {str(folder / 'last.pt')!r}: {message}"
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before


@pytest.mark.slow
@pytest.mark.parametrize("edit,message", [
    (lambda s: s.pop("config"), "no 'config' or 'model' entry; not a trained run's checkpoint"),
    (lambda s: s["config"]["algorithm"].update(gamma="abc"), "its config is not valid (algorithm.gamma: must lie in (0, 1]"),
    (lambda s: s["model"].update({k: v[:1] for k, v in list(s["model"].items())[:1]}), "its weights do not fit its model ("),
])
def test_eval_refuses_a_checkpoint_it_cannot_act_with_in_one_line(edit, message, smoke_run, tmp_path, capsys):
    """Issue #19 item 8: astg-eval on a checkpoint without config, with gamma 'abc' or with wrong tensor
    shapes crashed with a traceback."""
    folder = _finished_smoke_run(smoke_run, tmp_path)
    state = torch.load(folder / "best.pt", weights_only=True)
    edit(state)
    state.pop("digest", None)  # a file of older code (no digest)
    torch.save(state, folder / "best.pt")
    assert eval_main([str(folder), "--scenarios", "5", "--episodes", "2", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"astg-eval: checkpoint {str(folder / 'best.pt')!r}: {message}") and "\n" not in err


@pytest.mark.slow
def test_eval_workers_die_with_their_parent(tmp_path):
    """Issue #19 item 10: astg-eval --workers 2 killed with kill -9 left its two workers blocked forever."""
    import signal
    import time

    proc = subprocess.Popen([sys.executable, "-c", "from astg_rl.cli.eval import main; import sys; sys.exit(main())",
                             "checkpoints/sarl-s0", "checkpoints/rgl-s0", "--no-baselines", "--scenarios", "15",
                             "--episodes", "1000",
                             "--workers", "2", "--no-progress", "--out", str(tmp_path / "o")],
                            env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            cwd=Path(__file__).resolve().parents[1])  # jobs of minutes: the workers are busy

    def children():
        out = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True)
        return [int(pid) for pid in out.stdout.split()]

    deadline = time.time() + 60
    while time.time() < deadline and len(children()) < 2:
        time.sleep(0.2)
    workers = children()
    assert len(workers) >= 2
    time.sleep(12.0)  # the workers have imported torch and are inside their jobs (an idle one exits on its own)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    # a worker inside its job gets SIGKILL from the kernel at once; on a loaded machine one may still be
    # importing torch, and exits when its initializer finds the parent gone: 60 s, never forever
    deadline = time.time() + 60
    while time.time() < deadline and any(Path(f"/proc/{pid}").exists() for pid in workers):
        time.sleep(0.2)
    alive = [pid for pid in workers if Path(f"/proc/{pid}").exists()
             and "Z" not in Path(f"/proc/{pid}/stat").read_text().split()[2]]
    assert alive == []


@pytest.mark.slow
def test_one_flipped_byte_in_a_checkpoint_is_refused(smoke_run, tmp_path):
    """Issue #19 item 4: checkpoints carry a digest of their content, checked on load. A byte flipped in
    a weight is refused; a flip anywhere else is refused too, or lands in the zip container's padding
    and loads the very same content."""
    from astg_rl.checkpoint import state_digest

    folder = _finished_smoke_run(smoke_run, tmp_path)
    data = bytearray((folder / "best.pt").read_bytes())
    original = load_checkpoint(folder / "best.pt")
    weight = next(t for t in original["model"].values() if t.numel() >= 64).numpy().tobytes()
    at = data.find(weight[:64])
    assert at > 0
    flipped = bytearray(data)
    flipped[at + 10] ^= 0x08
    (folder / "bad.pt").write_bytes(flipped)
    with pytest.raises(CheckpointError, match="does not match its digest"):
        load_checkpoint(folder / "bad.pt")
    for offset in range(0, len(data), max(1, len(data) // 200)):  # 200 places through the file
        flipped = bytearray(data)
        flipped[offset] ^= 0x08
        (folder / "bad.pt").write_bytes(flipped)
        try:
            loaded = load_checkpoint(folder / "bad.pt")
        except CheckpointError:
            continue
        assert state_digest(loaded) == state_digest(original), offset


@pytest.mark.parametrize("override,message", [
    ("env.time_limit=1e9", "env.time_limit: a collection round of 4 worlds × 4000000000 steps needs at least "),
    ("algorithm.buffer_size=1000000000000", "algorithm.buffer_size: a replay buffer of 1000000000000 transitions needs "),
    ("env.n_headings=1000000", "env.n_headings: the lookahead over 5000001 actions in 4 worlds needs at least "),
    ("env.history=100000000", "env.history: a replay buffer of 2000 transitions with env.history=100000000 needs "),
    ("env.n_dynamic=100000", "env.n_dynamic: a replay buffer of 2000 transitions with env.n_dynamic=100000 needs "),
    ("env_batch=100000000", "env_batch: a collection round of 100000000 worlds × 100 steps needs at least "),
    ("seed=99999999999999999999", "seed: must be at most 9223372036854775807 (a 64-bit integer)"),
])
def test_values_that_would_exhaust_memory_are_refused_up_front(override, message, tmp_path):
    """Issue #19 item 7: these passed validation and then exhausted memory or overflowed (one of them after
    imitation, leaving a half-written folder); now they fail before anything is written."""
    run_dir = tmp_path / "run"
    with pytest.raises(ConfigError) as err:
        train(compose_cfg(override, f"run_dir={run_dir}"), run_dir)
    assert str(err.value).startswith(message) and "\n" not in str(err.value), str(err.value)
    assert not run_dir.exists()


@pytest.mark.slow
def test_the_shipped_schedules_fit_a_small_machine():
    """The memory check refuses nothing a shipped schedule needs, on a machine of 4 GiB."""
    from astg_rl.learning.config import check_memory

    for model in ("astg", "sarl", "rgl", "sgdqn"):
        for extra in ([], ["experiment=fast"], ["env.n_dynamic=15", "env.n_static=0"]):
            check_memory(train_config(OmegaConf.to_container(compose_cfg(f"model={model}", "~experiment", *extra),
                                                             resolve=True)), available=4 * 2**30)


def test_bad_arguments_are_named_as_the_user_gave_them(tmp_path, capsys):
    """Issue #19's "clearer messages": each names the flag, key or argument the user wrote."""
    import gymnasium

    import astg_rl  # noqa: F401 - registers the Gymnasium env
    from astg_rl import CrowdNavEnv

    cases = [(["--render", "0", "--render-scenario", "XX", "--render-only"], "astg-eval: --render-scenario: unknown ['XX']"),
             (["--seed", "-1", "--scenarios", "5", "--episodes", "1"], "astg-eval: --seed: must be >= 0, got -1")]
    selfish = tmp_path / "selfish.yaml"
    selfish.write_text("defaults: [selfish]\n")
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\x00\xff\xfe")
    cases += [(["--env", str(selfish), "--scenarios", "5", "--episodes", "1"],
               "astg-eval: env config selfish.yaml: its defaults include it again (selfish.yaml -> selfish.yaml)"),
              (["--env", str(binary), "--scenarios", "5", "--episodes", "1"], "astg-eval: env config binary.yaml: not valid YAML")]
    for args, message in cases:
        assert eval_main([*args, "--out", str(tmp_path / "o"), "--no-progress"]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(message) and "\n" not in err, err
    for batch in (True, 2.5, [2, 3]):
        with pytest.raises(ConfigError, match=r"^batch_size: must be one integer >= 1, got "):
            CrowdNavEnv(batch_size=batch)
    env = gymnasium.make("astg_rl/CrowdNav-v0")
    env.reset(seed=0)
    with pytest.raises(ConfigError, match=r"^action: index 1e\+20 is out of range$"):
        env.step(1e20)
    for episode in (2.7, True, "3"):
        with pytest.raises(ConfigError, match=r"^reset options: episode must be an integer index, got "):
            env.reset(options={"phase": "test", "episode": episode})
    env.reset(options={"phase": "test", "episode": 3})


@pytest.mark.parametrize("model,il_done,expected", [
    ("sarl", False, "imitation"),  # stopped during SARL's imitation phase
    ("sarl", True, "RL episode 420"),
    ("sgdqn", False, "RL episode 420"),  # SG-DQN has no imitation: it is in RL from its first episode
    ("sarl algorithm.il_episodes=0", False, "RL episode 420"),  # imitation on, but of no episode
])
def test_the_stop_line_says_where_the_checkpoint_stands(model, il_done, expected):
    """The line a stopped or interrupted run prints (and --dry-run's "would resume at") names the RL
    episode of a run without imitation, not "imitation" (its counters never mark imitation done)."""
    from astg_rl.cli.train import checkpoint_at

    config = OmegaConf.to_container(compose_cfg(*f"model={model}".split()), resolve=True)
    counters = {"episodes": 0 if expected == "imitation" else 420, "updates": 0, "il_done": il_done}
    assert checkpoint_at({"config": config, "counters": counters}) == expected


def test_a_fresh_run_refuses_a_value_read_from_the_environment(tmp_path, monkeypatch):
    """${oc.env:...} in a fresh run's config would land, resolved, in config.yaml, command.txt and every
    checkpoint: refused in one line naming the key, before the folder exists."""
    monkeypatch.setenv("ASTG_TEST_TOKEN", "s3cret")
    run_dir = tmp_path / "run"
    with pytest.raises(ConfigError, match=r"^logger.project: \$\{oc.env:ASTG_TEST_TOKEN\} reads the environment") as err:
        train(compose_cfg("logger.project=${oc.env:ASTG_TEST_TOKEN}", f"run_dir={run_dir}"), run_dir)
    assert "s3cret" not in str(err.value) and not run_dir.exists()



@pytest.mark.parametrize("override,message", [
    ("hydra/launcher=slurm", "astg-train: hydra/launcher: the SlurmLauncher runs the jobs of a sweep, and this is a single run"),
    ("+hydra.launcher.timeout_min=60", "astg-train: hydra.launcher.timeout_min: the basic launcher (this machine, one job after"),
])
def test_a_launcher_choice_that_would_be_ignored_is_refused(override, message, tmp_path):
    """Issue #44 item 6: without -m Hydra runs the one job here whatever the launcher, and the basic
    launcher drops keys added to it: both are refused in one line, before any folder is made."""
    out = subprocess.run([*TRAIN, "experiment=smoke", f"run_dir={tmp_path / 'run'}", override], env=ENV,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 2 and out.stderr.strip().startswith(message) and out.stderr.count("\n") == 1, out.stderr
    assert not (tmp_path / "run").exists()


def test_a_foreign_pickle_is_refused_in_one_line_without_torchs_warnings(tmp_path):
    import pickle

    path = tmp_path / "foreign.pt"
    pickle.dump({"format": 3, "x": 1}, path.open("wb"))  # protocol 4: torch.load warns about it
    out = subprocess.run([sys.executable, "-c", "from astg_rl.cli.eval import main; import sys; sys.exit(main())",
                          str(path), "--scenarios", "5", "--episodes", "1", "--out", str(tmp_path / "e")],
                         env=ENV, capture_output=True, text=True, timeout=300)
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    assert out.stderr.startswith(f"astg-eval: checkpoint {str(path)!r} holds objects other than tensors")


@pytest.mark.parametrize("damage", ["missing", "replaced"])
def test_a_resume_refuses_a_log_csv_the_checkpoint_was_not_written_with(damage, tmp_path):
    """Issue #44 item 3: a deleted log.csv was restarted (the training rows gone) and one replaced by
    bytes of the same length or longer was taken; the checkpoint now holds the log's length and sha256,
    and a resume checks the file against both before it writes anything."""
    run_dir = tmp_path / "run"
    train(compose_cfg("model=rgl", "algorithm.rl_episodes=4", "keep_last=true", "eval.episodes=0",
                      f"run_dir={run_dir}"), run_dir)
    (run_dir / "summary.json").unlink()  # as if stopped after its last checkpoint
    log = run_dir / "log.csv"
    if damage == "missing":
        log.unlink()
    else:
        log.write_bytes(b"x" * (log.stat().st_size + 10))
    before = snapshot(run_dir)
    with pytest.raises(CheckpointError, match="log.csv' is (missing|not the log the checkpoint was written with)") as err:
        train(compose_cfg(f"resume={run_dir}"), run_dir)
    assert "\n" not in str(err.value) and snapshot(run_dir) == before


@pytest.mark.slow
@pytest.mark.parametrize("workers, stop", [("1", "ctrl-c"), ("2", "ctrl-c"), ("2", "sigterm")])
def test_ctrl_c_stops_astg_eval_and_its_workers_in_one_line(workers, stop, tmp_path):
    """Issue #44 items 9 and 10: Ctrl-C (SIGINT to the terminal's whole process group) printed tracebacks
    and the workers went on with the queued jobs; after a SIGTERM to the parent alone its workers lived on
    for seconds. Now the workers ignore Ctrl-C, the parent stops them on either, and it says in one line
    where the finished jobs are, with the shell's code (130, 143); no worker outlives it."""
    import signal
    import time

    out = tmp_path / "eval"
    proc = subprocess.Popen([sys.executable, "-c", "from astg_rl.cli.eval import main; import sys; sys.exit(main())",
                             "--scenarios", "5", "10", "15", "--episodes", "400", "--workers", workers,
                             "--no-progress", "--out", str(out)], env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            # as from a terminal: under `pytest &` SIGINT is ignored, and so inherited
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    for _ in range(3000):  # until the first job is stored: the evaluation is under way, two jobs are left
        if list(out.glob("jobs/*/*.json")) or proc.poll() is not None:
            break
        time.sleep(0.1)
    assert proc.poll() is None, proc.communicate()[1]
    if stop == "ctrl-c":
        os.killpg(proc.pid, signal.SIGINT)
    else:
        os.kill(proc.pid, signal.SIGTERM)
    start = time.monotonic()
    _, err = proc.communicate(timeout=120)
    code, said = (130, "interrupted") if stop == "ctrl-c" else (143, "stopped by SIGTERM")
    assert time.monotonic() - start < 60 and proc.returncode == code, err
    assert "Traceback" not in err and err.strip().splitlines()[-1].startswith(f"astg-eval: {said}; the finished")
    assert 1 <= len(list(out.glob("jobs/*/*.json"))) < 3  # what finished is kept, and it did stop early
    for _ in range(50):  # no worker outlives it (multiprocessing's resource tracker ends once its pipe closes)
        left = subprocess.run(["pgrep", "-g", str(proc.pid)], capture_output=True, text=True).stdout.split()
        if not left:
            break
        time.sleep(0.1)
    assert left == [], subprocess.run(["ps", "-o", "pid,cmd", "-g", str(proc.pid)], capture_output=True, text=True).stdout


@pytest.mark.slow
def test_a_killed_worker_ends_astg_eval_in_one_line_and_keeps_the_finished_jobs(tmp_path):
    """A worker killed from outside (the kernel's out-of-memory killer, a kill -9) broke the pool, and every
    queued job printed its own traceback of BrokenProcessPool; now one line says what happened, where the
    finished jobs are and how to continue, and the other worker is stopped."""
    import signal
    import time

    out = tmp_path / "eval"
    proc = subprocess.Popen([sys.executable, "-c", "from astg_rl.cli.eval import main; import sys; sys.exit(main())",
                             "--scenarios", "5", "10", "15", "--episodes", "400", "--workers", "2",
                             "--no-progress", "--out", str(out)], env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    for _ in range(3000):
        if list(out.glob("jobs/*/*.json")) or proc.poll() is not None:
            break
        time.sleep(0.1)
    assert proc.poll() is None, proc.communicate()[1]
    children = subprocess.run(["pgrep", "-P", str(proc.pid), "-f", "multiprocessing.spawn"], capture_output=True,
                              text=True).stdout.split()
    os.kill(int(children[0]), signal.SIGKILL)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1 and err.count("\n") == 1, err
    assert err.startswith("astg-eval: a worker process died") and f"{out}/jobs" in err
    assert list(out.glob("jobs/*/*.json"))


def start_sweep_script(tmp_path, overrides: str, subdir: str, then: str = "") -> subprocess.Popen:
    """A script that runs `astg-train -m OVERRIDES` on two joblib workers through launch/stoppable.sh into
    tmp_path/sweep/<${subdir}>/, then the command ``then``; started in a session of its own."""
    script = tmp_path / "sweep.sh"
    script.write_text(f'source {REPO / "launch" / "stoppable.sh"}\n'
                      f'stoppable {sys.executable} -c "from astg_rl.cli.train import main; main()" -m {overrides} '
                      f'hydra/launcher=two_at_a_time hydra.sweep.dir={tmp_path / "sweep"} '
                      f'"hydra.sweep.subdir=\\${{{subdir}}}"\n{then}\n')
    return subprocess.Popen(["bash", str(script)], env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)


@pytest.mark.slow
def test_a_sigterm_to_a_sweep_script_stops_its_jobs_with_their_state_saved_and_starts_no_other(tmp_path):
    """Issue #44 item 9: `kill <launch script>` left the sweep's joblib workers running their jobs for hours.
    Now the script hands SIGTERM to astg-train, which hands it to its workers: each running job saves its
    round (last.pt, its one line in train.out), the queued job never starts, the script's next command does
    not run, it ends with 143, and no process of it is left."""
    import signal
    import time

    sweep = tmp_path / "sweep"
    proc = start_sweep_script(tmp_path, "seed=0,1,2 experiment=smoke model=rgl algorithm.rl_episodes=100000 "
                              "algorithm.val_every_episodes=100000 checkpoint_every_episodes=100000", "seed",
                              then="echo the next command ran")
    def in_rl(job: str) -> bool:
        log = sweep / job / "log.csv"
        return log.exists() and "train/episodes" in log.read_text()

    for _ in range(3000):  # both running jobs are in their RL loop
        if (in_rl("0") and in_rl("1")) or proc.poll() is not None:
            break
        time.sleep(0.1)
    assert proc.poll() is None, proc.communicate()
    os.kill(proc.pid, signal.SIGTERM)  # the script alone, as `kill PID` does
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 143 and "the next command ran" not in out, (out, err)
    assert "sweep stopped by SIGTERM" in err, err
    for job in ("0", "1"):
        assert (sweep / job / "last.pt").exists() and not (sweep / job / "summary.json").exists()
        assert "stopped by SIGTERM; the last checkpoint is at RL episode" in (sweep / job / "train.out").read_text()
    assert not (sweep / "2").exists()
    left = subprocess.run(["pgrep", "-s", str(proc.pid)], capture_output=True, text=True).stdout.split()
    for _ in range(100):
        if not left:
            break
        time.sleep(0.1)
        left = subprocess.run(["pgrep", "-s", str(proc.pid)], capture_output=True, text=True).stdout.split()
    assert left == [], subprocess.run(["ps", "-o", "pid,cmd", "-s", str(proc.pid)], capture_output=True, text=True).stdout


@pytest.mark.slow
def test_a_hydra_callback_that_does_not_import_is_refused_in_one_whole_line(tmp_path):
    """Issue #44 item 7: the refusal of a callback (or any _target_) that does not import ended mid-sentence
    ("... (Error loading 'x.Cls':)") and told the user to set HYDRA_FULL_ERROR, which astg-train sets."""
    out = subprocess.run([*TRAIN, "-m", "experiment=smoke", "+hydra.callbacks.mine._target_=nonexist.Cls",
                          f"hydra.sweep.dir={tmp_path / 'sweep'}"], env=ENV, capture_output=True, text=True, timeout=300)
    assert out.returncode == 2 and out.stderr == (
        "astg-train: _target_ 'nonexist.Cls' cannot be imported (No module named 'nonexist')\n"), out.stderr


@pytest.mark.slow
def test_a_sigterm_to_a_sweep_with_an_idle_worker_still_lets_the_busy_one_save(tmp_path):
    """The review of item 9: a worker idle between jobs (its jobs done, its sibling still busy) died of the
    SIGTERM, and joblib's loky then killed the busy sibling mid-round. Now an idle worker only says it
    has nothing to save, and the busy job saves its round."""
    import signal
    import time

    sweep = tmp_path / "sweep"
    proc = start_sweep_script(tmp_path, "algorithm.rl_episodes=4,100000,4 experiment=smoke model=rgl eval.episodes=0 "
                              "algorithm.val_every_episodes=4 checkpoint_every_episodes=4", "hydra.job.num")
    for _ in range(6000):  # the short jobs done (one worker idle), the long one in its RL loop
        done = all((sweep / job / "summary.json").exists() for job in ("0", "2"))
        log = sweep / "1" / "log.csv"
        if (done and log.exists() and "train/episodes" in log.read_text()) or proc.poll() is not None:
            break
        time.sleep(0.1)
    assert proc.poll() is None, proc.communicate()
    time.sleep(1)
    os.kill(proc.pid, signal.SIGTERM)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 143 and "its running jobs saved their state" in err, (out, err)
    assert "stopped by SIGTERM; the last checkpoint is at RL episode" in (sweep / "1" / "train.out").read_text()
    assert (sweep / "1" / "last.pt").exists() and not (sweep / "1" / "summary.json").exists()
