"""Exact resume at any kill point: after imitation, between RL checkpoints, during a validation, during
the final test. A crash is injected in-process at that point (the files are then what a kill -9 leaves:
every write is atomic and the CSV is flushed per row); the run is resumed and must end exactly where
the uninterrupted run ends: weights, optimizer, target, counters, RNG, best.pt, log.csv, summary.json."""

import csv
import json
import sys
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir

from astg_rl.checkpoint import load_checkpoint
from astg_rl.config import CONFIG_DIR, ConfigError
from astg_rl.learning.train import train

train_module = sys.modules["astg_rl.learning.train"]

# ε stays high (exploration draws every step), several RL checkpoints and validations, a final test
# rounds of 4 episodes: RL checkpoints at 12 and 24, validations at 8, 16, 24
ARGS = ["experiment=smoke", "model=sarl", "algorithm.rl_episodes=24", "algorithm.updates_per_episode=6",
        "algorithm.epsilon_decay_episodes=1000", "algorithm.val_every_episodes=8", "checkpoint_every_episodes=12",
        "eval.episodes=4"]


class Crash(BaseException):
    """Stands in for kill -9 (a BaseException, so nothing in the trainer catches it)."""


def compose_cfg(*overrides):
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        return compose("train", overrides=[*ARGS, *overrides])


def resume_cfg(run_dir: Path):
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        return compose("train", overrides=[f"resume={run_dir}"])


def log_rows(run_dir: Path):
    with open(run_dir / "log.csv") as f:
        return [(r["step"], r["key"], r["value"]) for r in csv.DictReader(f) if not r["key"].startswith("time/")]


def summary(run_dir: Path):
    data = json.loads((run_dir / "summary.json").read_text())
    data.pop("time")
    data.pop("run_dir")
    return data


def assert_same_tensors(a, b, where=""):
    if isinstance(a, torch.Tensor):
        assert torch.equal(a, b), where
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for key in a:
            assert_same_tensors(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same_tensors(x, y, f"{where}[{i}]")
    elif where.endswith(("collect_s", "update_s", "csv_bytes", "csv_sha256", "wall_s")):
        pass  # timings (and the CSV's size and digest, which hold the wall times) differ
    else:
        assert a == b, where


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("straight") / "run"
    train(compose_cfg(f"run_dir={run_dir}"), run_dir)
    return run_dir


def crash_when(monkeypatch, name, condition):
    """Makes ``train_module.<name>`` raise Crash when ``condition(*args)`` holds on a call."""
    original = getattr(train_module, name)

    def wrapped(*args, **kwargs):
        if condition(*args, **kwargs):
            raise Crash(name)
        return original(*args, **kwargs)

    monkeypatch.setattr(train_module, name, wrapped)


def _crash_at_round_log(monkeypatch, should_crash):
    """Crashes when a round's train/episodes row is about to be logged (its updates are done, its
    checkpoint not yet taken), on the first round for which ``should_crash(episodes, rounds_since_12)``."""
    seen = {"after_12": 0}

    class CrashingLogger(train_module.RunLogger):
        def log(self, metrics, step):
            if "train/episodes" in metrics:
                if step >= 12:
                    seen["after_12"] += 1
                if should_crash(step, seen["after_12"]):
                    raise Crash("log")
            return super().log(metrics, step)

    monkeypatch.setattr(train_module, "RunLogger", CrashingLogger)


def _after_imitation(monkeypatch):
    # round 1 of RL: its updates are done, the IL checkpoint is the only one
    _crash_at_round_log(monkeypatch, lambda episodes, after_12: episodes < 12)


def _between_rl_checkpoints(monkeypatch):
    # a round after the one that wrote the RL checkpoint at >= 12 episodes, before the one at 24
    _crash_at_round_log(monkeypatch, lambda episodes, after_12: after_12 == 2)


def _during_validation(monkeypatch):
    calls = {"n": 0}

    def second_validation(cfg, make_policy, episodes, phase, *rest):
        calls["n"] += phase == "val"
        return phase == "val" and calls["n"] == 2

    crash_when(monkeypatch, "evaluate_policy", second_validation)


def _during_final_test(monkeypatch):
    crash_when(monkeypatch, "evaluate_policy", lambda cfg, make_policy, episodes, phase, *rest: phase == "test")


@pytest.mark.slow
@pytest.mark.parametrize("inject", [_after_imitation, _between_rl_checkpoints, _during_validation, _during_final_test],
                         ids=["after-imitation", "between-rl-checkpoints", "during-validation", "during-final-test"])
def test_resume_after_a_crash_ends_exactly_like_the_uninterrupted_run(inject, uninterrupted, tmp_path, monkeypatch):
    run_dir = tmp_path / "run"
    with monkeypatch.context() as patch:
        inject(patch)
        with pytest.raises(Crash):
            train(compose_cfg(f"run_dir={run_dir}"), run_dir)
    assert not (run_dir / "summary.json").exists()
    train(resume_cfg(run_dir), run_dir, [f"resume={run_dir}"])

    a, b = load_checkpoint(uninterrupted / "last.pt"), load_checkpoint(run_dir / "last.pt")
    for key in ("model", "loss", "optim", "target_copy", "counters", "best", "rng", "actor_rng",
                "env_counters", "round_log"):
        assert_same_tensors(a[key], b[key], key)
    assert a["buffer"] is None and b["buffer"] is None  # the compact state: the buffer is rebuilt by replay
    assert_same_tensors(load_checkpoint(uninterrupted / "best.pt")["model"], load_checkpoint(run_dir / "best.pt")["model"])
    assert log_rows(uninterrupted) == log_rows(run_dir)
    assert summary(uninterrupted) == summary(run_dir)


@pytest.mark.slow
def test_the_rebuilt_buffer_equals_the_stored_one(tmp_path):
    """last.pt with checkpoint_buffer=true holds both the buffer and the replay log: replaying the log
    into an empty buffer gives the same rows, length and write position (the buffer has wrapped)."""
    from omegaconf import OmegaConf

    from astg_rl.learning.config import train_config
    from astg_rl.learning.factories import REPLAY_KEYS, make_buffer, make_collector, make_loss, make_value_net
    from astg_rl.learning.replay_log import RoundLog, rebuild_buffer
    from astg_rl.learning.target_cache import TargetCache

    run_dir = tmp_path / "full"
    train(compose_cfg("checkpoint_buffer=true", "algorithm.buffer_size=500", "eval.episodes=0", f"run_dir={run_dir}"),
          run_dir)
    state = load_checkpoint(run_dir / "last.pt")
    cfg = train_config(state["config"])
    log = RoundLog(cfg.algorithm.buffer_size, cfg.env_batch * cfg.env.max_steps)
    log.load_state_dict(state["round_log"])
    assert log.first_round > 0  # older rounds were dropped: the buffer wrapped
    buffer = make_buffer(cfg)
    rebuild_buffer(log, buffer, lambda policy: make_collector(cfg, policy), REPLAY_KEYS)
    loss = make_loss(cfg, make_value_net(cfg))
    loss.load_state_dict(state["loss"])
    TargetCache(loss).refresh(buffer)  # the cached target outputs come back bit for bit too
    rebuilt, stored = buffer.state_dict(), state["buffer"]
    assert rebuilt["_writer"] == stored["_writer"] and rebuilt["_storage"]["_len"] == stored["_storage"]["_len"] == 500
    assert_same_tensors(rebuilt["_storage"]["_storage"], stored["_storage"]["_storage"], "rows")


@pytest.mark.slow
def test_the_compact_state_is_small(tmp_path):
    run_dir = tmp_path / "compact"
    train(compose_cfg("eval.episodes=0", f"run_dir={run_dir}"), run_dir)
    full = tmp_path / "full"
    train(compose_cfg("eval.episodes=0", "checkpoint_buffer=true", f"run_dir={full}"), full)
    compact_size, full_size = (run_dir / "last.pt").stat().st_size, (full / "last.pt").stat().st_size
    # SARL's weights, target and Adam moments are ~1.5 MB; this 2000-transition buffer alone ~3 MB
    assert compact_size < full_size / 2 and compact_size < 5_000_000


@pytest.mark.slow
def test_a_cluster_signal_mid_rl_saves_the_round_and_the_resumed_run_ends_like_the_uninterrupted_one(
        uninterrupted, tmp_path):
    """SLURM's SIGTERM (or the SIGUSR1/2 sent before a time limit) mid-RL, for real: the run finishes its
    round, writes last.pt there (between two periodic checkpoints), says so in one line and exits 143;
    resumed, it ends exactly where the uninterrupted run ends."""
    import signal
    import subprocess
    import time

    run_dir = tmp_path / "run"
    err_path = tmp_path / "stderr.txt"
    with open(err_path, "w") as err_file:
        proc = subprocess.Popen([sys.executable, "-c", "from astg_rl.cli.train import main; main()", *ARGS,
                                 f"run_dir={run_dir}"], stdout=subprocess.DEVNULL, stderr=err_file,
                                env={**__import__("os").environ, "WANDB_MODE": "disabled"})
        deadline = time.time() + 600
        while time.time() < deadline and proc.poll() is None and not any(
                key == "train/episodes" for _, key, _ in (log_rows(run_dir) if (run_dir / "log.csv").exists() else [])):
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=600)
    lines = [line for line in err_path.read_text().splitlines() if line.strip() and "[torchrl]" not in line]
    stopped = load_checkpoint(run_dir / "last.pt")["counters"]["episodes"]
    assert proc.returncode == 128 + signal.SIGTERM and len(lines) == 1, err_path.read_text()
    assert lines[0] == (f"astg-train: stopped by SIGTERM; the last checkpoint is at RL episode {stopped}; "
                        f"continue exactly with astg-train resume={run_dir}")
    assert 0 < stopped < 24 and not (run_dir / "summary.json").exists()
    train(resume_cfg(run_dir), run_dir, [f"resume={run_dir}"])
    a, b = load_checkpoint(uninterrupted / "last.pt"), load_checkpoint(run_dir / "last.pt")
    for key in ("model", "optim", "counters", "best", "actor_rng", "env_counters", "round_log"):
        assert_same_tensors(a[key], b[key], key)
    # torch's global generator; Python's and NumPy's (unused by the run) differ between a CLI and a pytest process
    assert_same_tensors(a["rng"]["torch_cpu"], b["rng"]["torch_cpu"], "rng.torch_cpu")
    assert log_rows(uninterrupted) == log_rows(run_dir)
    assert summary(uninterrupted) == summary(run_dir)


def test_the_signal_goes_on_to_its_previous_handler_once_the_state_is_saved(tmp_path, monkeypatch):
    """submitit requeues a job from its own SIGUSR2 handler: the trainer saves the round first, then hands
    the signal on to that handler (here a stand-in that records the call)."""
    import os
    import signal

    from astg_rl.cli.train import _train

    handed: list[int] = []
    previous = signal.signal(signal.SIGUSR2, lambda signum, frame: handed.append(signum))
    real_log = train_module.RunLogger.log

    def log_then_signal(self, values, step):  # the signal lands mid-round, right after its first log row
        real_log(self, values, step)
        if "train/episodes" in values and not handed:
            os.kill(os.getpid(), signal.SIGUSR2)
    monkeypatch.setattr(train_module.RunLogger, "log", log_then_signal)
    run_dir = tmp_path / "run"
    try:
        with pytest.raises(SystemExit) as exit_info:
            _train(compose_cfg(f"run_dir={run_dir}"), run_dir, [], "astg-train")
    finally:
        signal.signal(signal.SIGUSR2, previous)
    assert exit_info.value.code == 128 + signal.SIGUSR2 and handed == [signal.SIGUSR2]
    state = load_checkpoint(run_dir / "last.pt")
    first_round = next(int(float(value)) for _, key, value in log_rows(run_dir) if key == "train/episodes")
    assert state["counters"]["episodes"] == first_round and state["counters"]["il_done"]  # that round, saved


REPO = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_every_committed_run_folder_resumes_on_todays_keys_and_a_sweep_job_continues_it():
    """A key added since a run was written (e.g. collector.ray_address) must not stop its resume: every
    shipped and in-flight folder (checkpoints/, checkpoints/paper/) reads with no key left to today's
    default, and the sweep job of its model and seed (paper.sh as a sweep) would continue it."""
    from omegaconf import OmegaConf

    from astg_rl.learning.config import defaulted_keys, train_config
    from astg_rl.learning.run_folder import read_config, sweep_job_resume

    folders = sorted(p.parent for p in REPO.glob("checkpoints/**/config.yaml"))
    assert folders
    for folder in folders:
        data = read_config(folder)
        assert defaulted_keys(data, train_config(data)) == [], folder
    for folder in (f for f in folders if f.parent.name == "paper"):
        model, seed = folder.name.rsplit("-s", 1)
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
            job = compose("train", overrides=[f"model={model}", f"seed={seed}", "progress=false"])
        assert sweep_job_resume(OmegaConf.to_container(job, resolve=True), folder) == str(folder)
    folder = next(f for f in folders if f.parent.name == "paper")  # a newer key set to other than the run's
    model, seed = folder.name.rsplit("-s", 1)
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        job = compose("train", overrides=[f"model={model}", f"seed={seed}", "env.robot.visible=true"])
    with pytest.raises(ConfigError, match=r"holds a run of another config \(env.robot.visible differ\)"):
        sweep_job_resume(OmegaConf.to_container(job, resolve=True), folder)


@pytest.mark.parametrize("copies, same", [(None, True), (20, True), (26, True), (27, False), (100, False)])
def test_a_floor_of_target_copies_that_the_runs_schedule_meets_is_the_same_run(copies, same, tmp_path):
    """Issue #45 item 2: launch/fast.sh refused the shipped ASTG and SARL runs, trained before
    algorithm.min_target_copies existed (no floor), because today's fast schedule sets 20. A floor the
    run's own schedule already meets (1300 RL episodes, a copy every 50: 26 copies) trains the same run
    and continues it; a floor that shortens the period is another run, refused naming the key."""
    from omegaconf import OmegaConf

    from astg_rl.learning.run_folder import sweep_job_resume

    folder = tmp_path / "run"
    folder.mkdir()
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        trained = compose("train", overrides=["experiment=fast", "model=astg", "algorithm.min_target_copies=null"])
        job = compose("train", overrides=["experiment=fast", "model=astg", f"algorithm.min_target_copies={copies or 'null'}"])
    run = OmegaConf.to_container(trained, resolve=True)
    assert (run["algorithm"]["rl_episodes"], run["algorithm"]["target_update_episodes"]) == (1300, 50)
    (folder / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(run)))  # as a run writes it: resolved
    if same:
        assert sweep_job_resume(OmegaConf.to_container(job, resolve=True), folder) == str(folder)
    else:
        with pytest.raises(ConfigError, match=r"another config \(algorithm.min_target_copies differ\)"):
            sweep_job_resume(OmegaConf.to_container(job, resolve=True), folder)
