"""End-to-end training through the real entry point: every model, resume after kill -9, bad input."""

import csv
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir

from astg_rl.checkpoint import CheckpointError, load_checkpoint
from astg_rl.cli.eval import main as eval_main
from astg_rl.config import CONFIG_DIR, ConfigError
from astg_rl.learning.train import train

TRAIN = [sys.executable, "-c", "from astg_rl.cli.train import main; main()"]
ENV = {**os.environ, "WANDB_MODE": "disabled", "HYDRA_FULL_ERROR": "0"}


def compose_cfg(*overrides):
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        return compose("train", overrides=["experiment=smoke", *overrides], return_hydra_config=False)


def logged_keys(run_dir: Path) -> set[str]:
    with open(run_dir / "log.csv") as f:
        return {row["key"] for row in csv.DictReader(f)}


@pytest.mark.slow
@pytest.mark.parametrize("model", ["astg", "sarl", "rgl", "sgdqn"])
def test_tiny_run_per_model(model, tmp_path):
    run_dir = tmp_path / model
    summary = train(compose_cfg(f"model={model}", f"run_dir={run_dir}"), run_dir)
    assert summary["episodes"] == 8
    assert {"config.yaml", "last.pt", "best.pt", "log.csv", "summary.json"} <= {p.name for p in run_dir.iterdir()}
    keys = logged_keys(run_dir)
    assert {"train/loss", "train/epsilon", "eval/val_success", "eval/test_success", "time/collect_s"} <= keys
    assert ("train/il_loss" in keys) == (model != "sgdqn")  # SG-DQN has no imitation phase
    state = load_checkpoint(run_dir / "last.pt")
    assert state["counters"]["episodes"] == 8
    assert state["counters"]["updates"] == 8 * (2 if model != "sgdqn" else 2)
    assert 0.0 <= summary["test"]["success"] <= 1.0


@pytest.mark.slow
def test_entry_point_writes_a_self_describing_run_folder(tmp_path):
    run_dir = tmp_path / "run"
    out = subprocess.run([*TRAIN, "experiment=smoke", "model=sarl", f"run_dir={run_dir}"], env=ENV,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "| sarl |" in out.stdout
    saved = (run_dir / "config.yaml").read_text()
    assert "name: sarl" in saved and "scenario: train_mix" in saved and "resume: null" in saved
    # the command that started it, to repeat it as it was (a shipped checkpoint says what trained it)
    assert (run_dir / "command.txt").read_text() == f"astg-train experiment=smoke model=sarl run_dir={run_dir}\n"


def _final_weights(run_dir: Path):
    return load_checkpoint(run_dir / "last.pt")["model"]


@pytest.mark.slow
def test_kill_and_resume_gives_the_uninterrupted_result(tmp_path):
    args = ["experiment=smoke", "model=sarl", "algorithm.rl_episodes=16", "eval.episodes=8"]
    straight, broken = tmp_path / "straight", tmp_path / "broken"
    done = subprocess.run([*TRAIN, *args, f"run_dir={straight}"], env=ENV, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]

    proc = subprocess.Popen([*TRAIN, *args, f"run_dir={broken}"], env=ENV, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline:  # kill -9 mid-RL, after an RL checkpoint (every 4 episodes)
        log = broken / "log.csv"
        rows = [line.split(",") for line in log.read_text().splitlines()[1:]] if log.exists() else []
        if any(row[1] == "train/episodes" and 6 <= int(row[0]) < 16 for row in rows if len(row) == 4):
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    killed_at = load_checkpoint(broken / "last.pt")["counters"]["episodes"]
    assert killed_at < 16, "the run finished before it could be killed"

    # what a session commits: the config, the compact state, the best weights and the log, in a fresh folder
    committed = tmp_path / "fresh_clone" / "run"
    committed.mkdir(parents=True)
    for name in ("config.yaml", "command.txt", "last.pt", "best.pt", "log.csv"):
        if (broken / name).exists():
            (committed / name).write_bytes((broken / name).read_bytes())
    assert (committed / "last.pt").stat().st_size < 5_000_000
    broken = committed
    resumed = subprocess.run([*TRAIN, f"resume={broken}"], env=ENV, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    a, b = _final_weights(straight), _final_weights(broken)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert (straight / "summary.json").read_text().split('"time"')[0] == \
        (broken / "summary.json").read_text().split('"time"')[0].replace(str(broken), str(straight))
    # the CSV holds each step once
    with open(broken / "log.csv") as f:
        episodes = [int(r["step"]) for r in csv.DictReader(f) if r["key"] == "train/episodes"]
    assert episodes == sorted(set(episodes))


@pytest.mark.slow
def test_multisync_collector_with_two_workers(tmp_path):
    run_dir = tmp_path / "multi"
    summary = train(compose_cfg("model=rgl", "collector.backend=multisync", "collector.workers=2",
                                "env_batch=2", f"run_dir={run_dir}"), run_dir)
    assert summary["episodes"] == 8


@pytest.mark.slow
@pytest.mark.parametrize("override,message", [
    ("+model.spatial_layr=gat", "model.spatial_layr: unknown key"),
    ("env.robot.radius=-1", "env.robot.radius: must be a positive number"),
    ("collector.backend=mpi", "collector.backend: must be"),
    ("algorithm.name=ppo", "algorithm.name: unknown algorithm"),  # the loss is the algorithm's
    ("model.spatial_layer=foo", "model.spatial_layer: unknown graph layer 'foo'"),  # the key, not "graph layer"
    ("env.robot.radius=1e308", "env.robot.radius: must be smaller than env.circle_radius"),  # not "lower n_dynamic"
])
def test_bad_config_fails_in_one_line_and_writes_nothing(override, message, tmp_path):
    run_dir = tmp_path / "bad"
    out = subprocess.run([*TRAIN, "experiment=smoke", f"run_dir={run_dir}", override], env=ENV,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert lines[-1].startswith(f"astg-train: {message}")
    assert not run_dir.exists()


@pytest.mark.slow
def test_corrupt_and_mismatched_checkpoints_are_refused(tmp_path):
    run_dir = tmp_path / "run"
    train(compose_cfg("model=rgl", "algorithm.rl_episodes=4", f"run_dir={run_dir}"), run_dir)
    good = (run_dir / "last.pt").read_bytes()
    (run_dir / "last.pt").write_bytes(good[: len(good) // 2])
    out = subprocess.run([*TRAIN, f"resume={run_dir}"], env=ENV, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "is corrupt or not a checkpoint" in out.stderr.splitlines()[-1]
    (run_dir / "last.pt").write_bytes(good)
    with pytest.raises(CheckpointError, match="different 'model' config"):
        load_checkpoint(run_dir / "last.pt", expect={**load_checkpoint(run_dir / "last.pt")["config"],
                                                      "model": {"name": "astg"}})
    out = subprocess.run([*TRAIN, f"resume={run_dir}", "seed=3"], env=ENV, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 2 and "drop ['seed=3']" in out.stderr.splitlines()[-1]
    if not torch.cuda.is_available():  # device= is the one override a resume takes, and it is checked
        out = subprocess.run([*TRAIN, f"resume={run_dir}", "device=cuda"], env=ENV, capture_output=True,
                             text=True, timeout=120)
        assert out.returncode == 2 and out.stderr.splitlines()[-1] == \
            "astg-train: device: cuda requested, but this machine has no CUDA device (use cpu)"


def test_ray_backend_without_ray_says_so(monkeypatch):
    import importlib.util

    from astg_rl.config import ConfigError
    from astg_rl.learning.config import CollectorConfig

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "ray" else real(name, *a))
    with pytest.raises(ConfigError, match=r'collector.backend: ray: needs ray, which is not installed \(pip install -e "\.\[ray\]"\)'):
        CollectorConfig(backend="ray").validate()


@pytest.mark.parametrize("address,line", [
    ("127.0.0.1:1", "collector.ray_address: no Ray cluster answers at '127.0.0.1:1' (Connection refused)"),
    ("ray://127.0.0.1:1", "collector.ray_address: no Ray cluster answers at 'ray://127.0.0.1:1' (Connection refused)"),
    ("nowhere", "collector.ray_address: a Ray cluster's address is host:port, got 'nowhere'"),
])
def test_a_ray_address_that_does_not_answer_is_one_line_at_once(address, line):
    """ray.init waits minutes on an address where nothing listens; the config check answers in seconds."""
    pytest.importorskip("ray")
    from astg_rl.config import ConfigError
    from astg_rl.learning.config import CollectorConfig

    with pytest.raises(ConfigError) as err:
        CollectorConfig(backend="ray", ray_address=address).validate()
    assert str(err.value) == line
    with pytest.raises(ConfigError, match=r"collector.ray_address: only with collector.backend=ray \(got sync\)"):
        CollectorConfig(ray_address=address).validate()


def resolved_train_config(*overrides):
    from omegaconf import OmegaConf

    from astg_rl.learning.config import train_config

    return train_config(OmegaConf.to_container(compose_cfg(*overrides), resolve=True))


@pytest.mark.slow
def test_every_worker_of_a_multisync_round_runs_its_worlds_to_the_end(tmp_path):
    """A round of the multisync collector is env_batch worlds × max_steps steps per worker (TorchRL's
    MultiSyncCollector splits frames_per_batch over its workers: given one worker's round, each worker
    stopped at max_steps / workers, and episodes longer than that never finished)."""
    from astg_rl.envs.crowd_nav import CrowdNavEnv
    from astg_rl.learning.factories import make_actor, make_collector, make_value_net, shutting_down, train_env_config

    cfg = resolved_train_config("model=rgl", "collector.backend=multisync", "collector.workers=2", "env_batch=2")
    env = CrowdNavEnv(train_env_config(cfg), batch_size=cfg.env_batch, phase="train")
    actor = make_actor(cfg, make_value_net(cfg), env)
    with torch.no_grad(), shutting_down(make_collector(cfg, actor)) as collector:
        data = next(iter(collector))
    assert data.numel() == 2 * cfg.env_batch * cfg.env.max_steps  # both workers' worlds, every step
    done = data.get(("next", "done")).reshape(-1, cfg.env.max_steps)  # one row per world (time last)
    assert done.shape[0] == 4 and bool(done.any(dim=-1).all()), "a world's episode was cut short"


@pytest.mark.slow
def test_ray_collection_trains_checkpoints_and_resumes(tmp_path, monkeypatch):
    """collector.backend=ray on a local Ray (2 actors): the run trains, is interrupted after its first RL
    checkpoint, and the resumed run finishes from that checkpoint (its buffer travels in last.pt)."""
    ray = pytest.importorskip("ray")
    import astg_rl.learning.train as train_module

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)  # one local Ray for the run and its resume
    try:
        ray_run_stops_and_resumes(tmp_path, monkeypatch, train_module)
    finally:
        ray.shutdown()


def ray_run_stops_and_resumes(tmp_path, monkeypatch, train_module):
    run_dir = tmp_path / "ray"
    cfg = compose_cfg("model=rgl", "collector.backend=ray", "collector.workers=2", "env_batch=2",
                      "algorithm.rl_episodes=12", "checkpoint_every_episodes=4", "eval.episodes=0", f"run_dir={run_dir}")
    real_save = train_module.save_checkpoint

    def save_then_stop(path, state):  # a kill right after the first RL checkpoint
        real_save(path, state)
        if state["counters"]["il_done"] and state["counters"]["episodes"] >= 4:
            raise KeyboardInterrupt
    monkeypatch.setattr(train_module, "save_checkpoint", save_then_stop)
    with pytest.raises(KeyboardInterrupt):
        train(cfg, run_dir)
    stopped = load_checkpoint(run_dir / "last.pt")
    # a round of 4 worlds x 100 steps ends 4 episodes or more (a world reset early runs another): 4 to ~8
    assert 4 <= stopped["counters"]["episodes"] < 12 and stopped["buffer"] is not None
    monkeypatch.setattr(train_module, "save_checkpoint", real_save)
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        resume = compose("train", overrides=[f"resume={run_dir}"])
    summary = train(resume, run_dir, [f"resume={run_dir}"])
    assert summary["episodes"] == 12
    with open(run_dir / "log.csv") as f:
        episodes = [int(float(r["value"])) for r in csv.DictReader(f) if r["key"] == "train/episodes"]
    assert episodes == sorted(set(episodes)) and episodes[-1] == 12 and stopped["counters"]["episodes"] in episodes


@pytest.mark.slow
def test_multirun_sweep_writes_one_folder_per_combination(tmp_path):
    out = subprocess.run([*TRAIN, "-m", "experiment=smoke", "model=rgl", "seed=0,1", "eval.episodes=0",
                          "algorithm.rl_episodes=4", f"hydra.sweep.dir={tmp_path}"], env=ENV, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    runs = sorted(p.name for p in tmp_path.iterdir() if (p / "summary.json").exists())
    assert runs == ["0-rgl-s0", "1-rgl-s1"]
    seeds = [load_checkpoint(tmp_path / r / "last.pt")["config"]["seed"] for r in runs]
    assert seeds == [0, 1]


@pytest.mark.slow
@pytest.mark.parametrize("overrides,line", [
    (["hydra/launcher=slurmm"], "astg-train: hydra/launcher=slurmm: no such config; available: basic, joblib, ray, "
                                "ray_aws, slurm, submitit_local, submitit_slurm, two_at_a_time"),
    (["hydra/launcher=submitit_local", "hydra.launcher.partition=gpu"],
     "astg-train: hydra.launcher.partition: Key 'partition' not in 'LocalQueueConf'"),
])
def test_a_bad_launcher_is_one_line_and_starts_no_job(overrides, line, tmp_path):
    out = subprocess.run([*TRAIN, "-m", *overrides, "experiment=smoke", f"hydra.sweep.dir={tmp_path / 's'}"], env=ENV,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 2 and out.stderr.strip().splitlines()[-1] == line, out.stderr[-1500:]
    assert not (tmp_path / "s").exists()


def test_the_shipped_slurm_launcher_is_submitit_with_one_core_per_run_and_requeues():
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        cfg = compose("train", overrides=["hydra/launcher=slurm", "hydra.launcher.partition=cpu"],
                      return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("submitit_launcher.SlurmLauncher") and launcher.partition == "cpu"
    assert launcher.cpus_per_task == 1 and launcher.signal_delay_s == 300 and launcher.max_num_timeout == 20


@pytest.mark.slow
def test_a_sweep_run_again_into_its_folder_continues_its_own_runs_and_refuses_another_config(tmp_path):
    """A requeued SLURM job (or the sweep run again with a fixed hydra.sweep.dir) finds its folder started:
    its own run is resumed from last.pt, a finished one is left alone, one of another config is refused.
    Run again with keep_last=false (a key that is not the run's), each finished run drops its last.pt;
    every job appends what it printed to its folder's train.out."""
    from astg_rl.learning.run_folder import read_config

    sweep = ["-m", "experiment=smoke", "model=rgl", "seed=0,1", "eval.episodes=0", f"hydra.sweep.dir={tmp_path}"]
    first = subprocess.run([*TRAIN, *sweep, "algorithm.rl_episodes=4"], env=ENV, capture_output=True, text=True,
                           timeout=600)
    assert first.returncode == 0, first.stderr[-2000:]
    command = (tmp_path / "0-rgl-s0" / "command.txt").read_text().split()
    assert command[-1] == f"run_dir={tmp_path}/0-rgl-s0"  # the job's own folder: the command retrains into it
    assert read_config(tmp_path / "0-rgl-s0")["run_dir"] == f"{tmp_path}/0-rgl-s0"
    (tmp_path / "1-rgl-s1" / "summary.json").unlink()  # job 1 as a kill before its end leaves it
    log = (tmp_path / "1-rgl-s1" / "log.csv").read_text()
    again = subprocess.run([*TRAIN, *sweep, "algorithm.rl_episodes=4", "keep_last=false"], env=ENV,
                           capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr[-2000:]
    assert f"run folder {tmp_path}/0-rgl-s0: finished" in again.stdout
    assert f"run folder {tmp_path}/1-rgl-s1: resumed at RL episode 4" in again.stdout
    assert (tmp_path / "1-rgl-s1" / "summary.json").exists() and (tmp_path / "1-rgl-s1" / "log.csv").read_text() == log
    assert not (tmp_path / "0-rgl-s0" / "last.pt").exists() and not (tmp_path / "1-rgl-s1" / "last.pt").exists()
    printed = (tmp_path / "1-rgl-s1" / "train.out").read_text()
    assert printed.index("a fresh run") < printed.index("resumed at RL episode 4") < printed.index("last.pt removed")
    before = {p: p.read_bytes() for p in (tmp_path / "0-rgl-s0").iterdir()}
    other = subprocess.run([*TRAIN, *sweep, "algorithm.rl_episodes=6"], env=ENV, capture_output=True, text=True,
                           timeout=600)
    assert other.returncode == 2, other.stderr[-2000:]
    assert "holds a run of another config (algorithm.rl_episodes differ)" in other.stderr
    assert other.stderr.splitlines()[-1] == "astg-train: 2 job(s) of the sweep failed: [0, 1]"
    assert {p: p.read_bytes() for p in (tmp_path / "0-rgl-s0").iterdir()} == before


@pytest.mark.slow
@pytest.mark.parametrize("launcher", ["basic", "submitit_local", "joblib", "ray"])
def test_a_sweep_reports_its_failed_job_on_every_launcher_and_runs_the_others(launcher, tmp_path):
    """One job of the sweep fails (a radius no world can hold): the others finish in their folders, the
    failed one leaves none, and astg-train names it and exits 2, whichever launcher ran the jobs."""
    out = subprocess.run([*TRAIN, "-m", f"hydra/launcher={launcher}", "experiment=smoke", "model=rgl",
                          "env.robot.radius=0.3,9", "eval.episodes=0", "algorithm.rl_episodes=2",
                          f"hydra.sweep.dir={tmp_path}"], env=ENV, capture_output=True, text=True, timeout=600)
    assert out.returncode == 2, out.stderr[-3000:]
    lines = [line for line in out.stderr.splitlines() if line.startswith("astg-train")]
    assert lines[-1] == "astg-train: 1 job(s) of the sweep failed: [1]", out.stderr[-3000:]
    assert lines[-2].startswith("astg-train: job 1 (") and "env.robot.radius=9" in lines[-2]
    assert lines[-2].endswith("env.robot.radius: must be smaller than env.circle_radius (4.0 m), got 9.0")
    assert sum(line.startswith("astg-train: job 1 (") for line in lines) == 1  # said once, on any launcher
    assert (tmp_path / "0-rgl-s0" / "summary.json").exists() and not (tmp_path / "1-rgl-s0").exists()


@pytest.mark.slow
def test_bf16_autocast_changes_the_forward_passes_and_keeps_fp32_weights(tmp_path):
    """bf16=true runs the value network's forward passes in bfloat16 (the losses differ from fp32's
    with the same seed) while the weights and the optimizer stay in float32."""
    runs = {}
    for flag in ("false", "true"):
        run_dir = tmp_path / f"bf16-{flag}"
        train(compose_cfg("model=astg", f"bf16={flag}", "algorithm.rl_episodes=4", "eval.episodes=0",
                          f"run_dir={run_dir}"), run_dir)
        with open(run_dir / "log.csv") as f:
            runs[flag] = [float(r["value"]) for r in csv.DictReader(f) if r["key"] == "train/loss"]
        state = load_checkpoint(run_dir / "last.pt")
        assert all(v.dtype == torch.float32 for v in state["model"].values() if v.is_floating_point())
    assert len(runs["true"]) == len(runs["false"]) > 0 and all(math.isfinite(v) for v in runs["true"])
    assert runs["true"] != runs["false"]


@pytest.mark.slow
def test_wandb_offline_logs_what_the_csv_logs(tmp_path, monkeypatch):
    """logger=wandb in offline mode (no network): read back from wandb's own run file, wandb holds every
    row of log.csv at log.csv's step, imitation's epochs (all at step 0) included, and the config."""
    from tests.helpers import log_csv_rows, same_record, wandb_rows

    monkeypatch.setenv("WANDB_MODE", "offline")
    monkeypatch.setenv("WANDB_SILENT", "true")
    run_dir = tmp_path / "wb"
    summary = train(compose_cfg("model=rgl", "logger=wandb", "logger.mode=offline", "algorithm.rl_episodes=4",
                                "eval.episodes=0", f"run_dir={run_dir}"), run_dir)
    assert summary["episodes"] == 4
    service = subprocess.run(["pgrep", "-P", str(os.getpid()), "-f", "wandb-core"], capture_output=True, text=True)
    assert service.stdout == "", "wandb's service still runs (and may not have written the run) when train returns"
    logs = list((run_dir / "wandb").glob("offline-run-*/run-*.wandb"))
    assert len(logs) == 1, list((run_dir / "wandb").rglob("*"))
    csv_rows, logged = log_csv_rows(run_dir), wandb_rows(logs[0])
    assert len(logged) == len(csv_rows) and same_record(logged, csv_rows)
    assert sum(key == "train/il_loss" for _, key, _ in logged) > 1  # every imitation epoch, not the last
    data = logs[0].read_bytes()
    assert b"train_mix" in data and b"rgl" in data  # the resolved config


@pytest.mark.slow
def test_a_killed_then_resumed_run_leaves_the_whole_record_in_its_wandb_run(tmp_path):
    """kill -9 mid-run, then resume: the resumed wandb run (a new run of the folder's group) holds every
    row of log.csv, what the killed process had logged but not written included."""
    from tests.helpers import log_csv_rows, same_record, wandb_rows

    run_dir = tmp_path / "wb"
    env = {**os.environ, "WANDB_MODE": "offline", "WANDB_SILENT": "true"}
    args = ["experiment=smoke", "model=rgl", "logger=wandb", "logger.mode=offline", "algorithm.rl_episodes=40",
            "checkpoint_every_episodes=4", "eval.episodes=0"]
    proc = subprocess.Popen([sys.executable, "-c", "from astg_rl.cli.train import main; main()", *args,
                             f"run_dir={run_dir}"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 600
    while time.time() < deadline and proc.poll() is None:
        log = run_dir / "log.csv"
        if (run_dir / "last.pt").exists() and log.exists() and log.read_text().count("train/episodes") >= 3:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    assert not (run_dir / "summary.json").exists()
    done = subprocess.run([sys.executable, "-c", "from astg_rl.cli.train import main; main()", f"resume={run_dir}"],
                          env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-2000:]
    runs = sorted((run_dir / "wandb").glob("offline-run-*/run-*.wandb"), key=lambda p: p.stat().st_mtime)
    assert len(runs) == 2
    csv_rows, logged = log_csv_rows(run_dir), wandb_rows(runs[-1])
    assert len(logged) == len(csv_rows) and same_record(logged, csv_rows)
    assert max(step for step, _, _ in csv_rows) == 40


@pytest.mark.slow
def test_paper_script_sweeps_the_ten_runs_on_the_spec_schedules_and_skips_resumes_or_refuses(tmp_path):
    """launch/paper.sh: the ten runs (six methods at seed 0, then seeds 1 and 2 of ASTG and SARL) on each
    method's SPEC schedule as it is, as sweeps whose jobs say what they do (DRY_RUN=1, on the launcher an
    override names): a finished folder has nothing to do, one started on the paper schedule resumes, one
    started on the fast schedule is refused in one line and the script exits 2; nothing is written."""
    from omegaconf import OmegaConf

    runs = tmp_path / "paper"
    (runs / "astg-s0").mkdir(parents=True)
    (runs / "astg-s0" / "summary.json").write_text("{}")
    for name, experiment in (("astg-s0", []), ("sarl-s0", []), ("rgl-s0", ["experiment=fast"])):
        (runs / name).mkdir(exist_ok=True)
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
            cfg = compose("train", overrides=[*experiment, f"model={name[:-3]}", "progress=false"])
        OmegaConf.save(OmegaConf.create(OmegaConf.to_container(cfg, resolve=True)), runs / name / "config.yaml")
    before = sorted(p.relative_to(runs) for p in runs.rglob("*"))
    script = Path(__file__).resolve().parents[1] / "launch" / "paper.sh"
    out = subprocess.run(["bash", str(script), str(runs), "hydra/launcher=basic"], env={**ENV, "DRY_RUN": "1"},
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 2, out.stderr[-3000:]
    assert "training 10 runs on the paper schedule" in out.stdout
    said = dict(re.findall(r"^run folder \S+/(\w+-s\d): (.*)$", out.stdout, re.MULTILINE))
    assert said.pop("astg-s0").startswith("finished") and said.pop("sarl-s0") == "would start again (no checkpoint yet)"
    assert said == dict.fromkeys(["astg_spatial-s0", "astg_temporal-s0", "sgdqn-s0", "astg-s1", "sarl-s1", "astg-s2",
                                  "sarl-s2"], "would start a fresh run")
    assert f"run_dir: '{runs}/rgl-s0' holds a run of another config (algorithm." in out.stderr
    assert "astg-train: 1 job(s) of the sweep failed: [5]" in out.stderr  # rgl, the last job (longest first)
    assert sorted(p.relative_to(runs) for p in runs.rglob("*") if p.name not in ("multirun.yaml", ".failed", "5")) \
        == before


@pytest.mark.slow
def test_fast_script_is_the_shipped_set():
    """launch/fast.sh's sweeps are exactly the ten shipped folders of checkpoints/ (DRY_RUN=1: each job
    says what it would do), and every one is finished with nothing to do: the ASTG and SARL runs trained
    before algorithm.min_target_copies existed (no floor) count as today's schedule (a floor of 20), which
    leaves their target period as it was (issue #45 item 2: they were refused as another config)."""
    ck = Path(__file__).resolve().parents[1] / "checkpoints"
    script = Path(__file__).resolve().parents[1] / "launch" / "fast.sh"
    with tempfile.TemporaryDirectory() as sweep_files:  # the sweeps' own files (multirun.yaml) go elsewhere
        out = subprocess.run(["bash", str(script), str(ck), "hydra/launcher=basic",
                              f"hydra.sweep.dir={sweep_files}", f"hydra.sweep.subdir={ck}/${{model.name}}-s${{seed}}"],
                             env={**ENV, "DRY_RUN": "1"}, capture_output=True, text=True, timeout=300)
    said = dict(re.findall(r"^run folder \S+/(\w+-s\d): (.*)$", out.stdout, re.MULTILINE))
    shipped = sorted(p.parent.name for p in ck.glob("*/summary.json"))
    assert sorted(said) == shipped and len(shipped) == 10, out.stderr[-3000:]
    assert set(said.values()) == {"finished (summary.json is there); nothing to do"}
    assert out.returncode == 0 and "another config" not in out.stderr, out.stderr[-3000:]


def test_the_logs_wall_time_continues_across_a_resume(tmp_path):
    """log.csv's wall_s counts the run's time across resumes, for time-to-quality curves."""
    from types import SimpleNamespace

    from astg_rl.learning.logger import RunLogger

    csv_only = SimpleNamespace(backend="csv", project="", mode="disabled")
    first = RunLogger(tmp_path, csv_only, {})
    time.sleep(0.3)
    first.log({"train/loss": 1.0}, step=1)
    saved = first.state()
    first.close()
    assert saved["wall_s"] >= 0.3
    second = RunLogger(tmp_path, csv_only, {}, resume_state=saved)  # a new session, from the checkpoint
    second.log({"train/loss": 0.5}, step=2)
    second.close()
    with open(tmp_path / "log.csv") as f:
        walls = [float(r["wall_s"]) for r in csv.DictReader(f)]
    assert len(walls) == 2 and walls[1] >= 0.3 and walls[1] >= walls[0]


@pytest.mark.slow
def test_a_run_records_the_code_it_started_and_resumed_on(tmp_path):
    """provenance.log: one line per start and resume, with the episode, the git commit and the load."""
    run_dir = tmp_path / "run"
    train(compose_cfg("model=sarl", "eval.episodes=0", f"run_dir={run_dir}"), run_dir)
    (run_dir / "summary.json").unlink()  # as if killed during its final test
    train(compose_cfg(f"resume={run_dir}"), run_dir)
    lines = (run_dir / "provenance.log").read_text().splitlines()
    assert [line.split()[1:3] for line in lines] == [["start", "episode=0"], ["resume", "episode=8"]]
    commit = lines[0].split("commit=")[1].split()[0]
    assert re.fullmatch(r"[0-9a-f]{40}(\+dirty)?|unknown", commit), commit
    assert commit == "unknown" or re.search(r" src=[0-9a-f]{12} ", lines[0])
    assert re.search(r" load=\d+\.\d\d/\d+$", lines[1])


@pytest.mark.slow
def test_plugins_make_components_registered_in_python_nameable_from_the_cli(tmp_path, capsys):
    """plugins=[module] imports a user module from the current folder before the config is checked, so
    the graph layer it registers can be named; a module that fails to import is one line naming it. A
    resume or an evaluation imports it only when the user names it again (issue #44 item 1)."""
    (tmp_path / "my_layers.py").write_text(
        "from astg_rl.models import register_graph_layer\n"
        "from astg_rl.models.layers import RelationGCNLayer\n"
        "class HalfGCN(RelationGCNLayer):\n"
        "    pass\n"
        "register_graph_layer('half_gcn', HalfGCN)\n")
    run_dir = tmp_path / "run"
    overrides = ["model.spatial_layer=half_gcn", "eval.episodes=0", "algorithm.rl_episodes=2", f"run_dir={run_dir}"]
    with pytest.raises(ConfigError, match="unknown graph layer 'half_gcn'"):  # in this process: never imported
        train(compose_cfg(*overrides), run_dir, overrides)
    assert not run_dir.exists()
    args = [*TRAIN, "experiment=smoke", "plugins=[my_layers]", *overrides]
    out = subprocess.run(args, env=ENV, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "plugins:\n- my_layers" in (run_dir / "config.yaml").read_text()
    # a run folder or a checkpoint never makes the program import code: the user names the plugin again
    with pytest.raises(ConfigError) as refused:
        train(compose_cfg(f"resume={run_dir}"), run_dir, [f"resume={run_dir}"])
    assert "\n" not in str(refused.value)
    assert "names plugins ['my_layers']" in str(refused.value) and "plugins=[my_layers]" in str(refused.value)
    resumed = subprocess.run([*TRAIN, f"resume={run_dir}", "plugins=[my_layers]"], env=ENV, cwd=tmp_path,
                             capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    evaluate = [sys.executable, "-c", "from astg_rl.cli.eval import main; import sys; sys.exit(main())", str(run_dir),
                "--no-baselines", "--scenarios", "5", "--episodes", "2", "--workers", "2", "--out", str(tmp_path / "eval"),
                "--no-progress"]
    assert eval_main(evaluate[3:]) == 2  # in this process, which never imports the plugin
    assert "astg-eval --plugins my_layers" in capsys.readouterr().err
    evaluated = subprocess.run([*evaluate, "--plugins", "my_layers"], env=ENV, cwd=tmp_path, capture_output=True,
                               text=True, timeout=300)  # named by the user, imported in the workers too
    assert evaluated.returncode == 0, evaluated.stderr[-2000:]
    (tmp_path / "broken.py").write_text("raise RuntimeError('boom')\n")
    bad = subprocess.run([*TRAIN, "experiment=smoke", "plugins=[broken]", f"run_dir={tmp_path / 'b'}"], env=ENV,
                         cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2
    assert bad.stderr.strip() == "astg-train: plugins: cannot import 'broken' (RuntimeError: boom)"


@pytest.mark.slow
def test_training_says_where_it_stands_and_a_finished_run_is_left_alone(tmp_path):
    """The run folder is printed first (fresh, resumed at episode N, or resumed with no last.pt yet);
    resume= of a finished run says so and changes nothing."""
    run_dir = tmp_path / "run"
    fresh = subprocess.run([*TRAIN, "experiment=smoke", "model=rgl", "eval.episodes=2", f"run_dir={run_dir}"],
                           env=ENV, capture_output=True, text=True, timeout=300)
    assert fresh.returncode == 0, fresh.stderr[-2000:]
    assert fresh.stdout.splitlines()[0] == f"run folder {run_dir}: a fresh run"
    closing = fresh.stdout.splitlines()[-5:]  # issue #45: where the run is and what to do with it
    assert closing[0] == f"run folder {run_dir}: finished. Next:"
    assert [line.split()[0] for line in closing[1:]] == ["astg-eval", "astg-eval", "astg-progress", "astg-export"]
    assert "\x1b[" not in fresh.stdout + fresh.stderr and "[torchrl][INFO]" not in fresh.stdout + fresh.stderr
    before = {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()}
    again = subprocess.run([*TRAIN, f"resume={run_dir}"], env=ENV, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr[-2000:]
    assert again.stdout.strip() == (f"run folder {run_dir}: finished (summary.json is there); nothing to do "
                                    f"(delete summary.json to run its final test again)")
    assert {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()} == before
    (run_dir / "last.pt").unlink()  # as a shipped folder: best.pt, config.yaml, log.csv, summary.json
    shipped = subprocess.run([*TRAIN, f"resume={run_dir}"], env=ENV, capture_output=True, text=True, timeout=300)
    assert shipped.returncode == 0 and shipped.stdout.strip().endswith("nothing to do"), shipped.stderr[-2000:]
    assert {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()} == {
        k: v for k, v in before.items() if k != "last.pt"}
    early = tmp_path / "early"  # killed during imitation: a config.yaml and no last.pt
    early.mkdir()
    (early / "config.yaml").write_bytes(before["config.yaml"])
    restart = subprocess.run([*TRAIN, f"resume={early}"], env=ENV, capture_output=True, text=True, timeout=300)
    assert restart.returncode == 0, restart.stderr[-2000:]
    assert restart.stdout.splitlines()[0] == (f"run folder {early}: resumed, but there is no last.pt yet (stopped "
                                              f"before its first checkpoint): from the start")


@pytest.mark.slow
def test_a_defect_in_one_sweep_job_leaves_its_traceback_in_its_folder_and_the_others_run(tmp_path):
    """An exception that is not bad input (a plugin's graph layer that divides by zero) fails only its job,
    and astg-train names the job, the error and where its traceback is in one line and exits 2: in the
    run's train.out when the run had started (here, the layer fails once gradients are on: imitation), on
    the job's output when it failed before (in its first forward pass, building the collector; that job's
    folder is left as it was, none). The other job finishes."""
    (tmp_path / "faulty_layers.py").write_text(
        "import torch\n"
        "from astg_rl.models import register_graph_layer\n"
        "from astg_rl.models.layers import RelationGCNLayer\n"
        "class Faulty(RelationGCNLayer):\n"
        "    def forward(self, x, adj):\n"
        "        if torch.is_grad_enabled():\n"
        "            return 1 / 0\n"
        "        return super().forward(x, adj)\n"
        "class Broken(RelationGCNLayer):\n"
        "    def forward(self, x, adj):\n"
        "        return 1 / 0\n"
        "register_graph_layer('faulty', Faulty)\n"
        "register_graph_layer('broken', Broken)\n")
    sweep = tmp_path / "sweep"
    out = subprocess.run([*TRAIN, "-m", "experiment=smoke", "plugins=[faulty_layers]",
                          "model.spatial_layer=gat,faulty,broken", "eval.episodes=0", "algorithm.rl_episodes=2",
                          f"hydra.sweep.dir={sweep}"], env=ENV, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 2, out.stderr[-3000:]
    lines = [line for line in out.stderr.splitlines() if line.startswith("astg-train")]
    assert lines[-1] == "astg-train: 2 job(s) of the sweep failed: [1, 2]"
    assert lines[-3].startswith("astg-train: job 1 (") and "model.spatial_layer=faulty" in lines[-3]
    assert lines[-3].endswith(f"ZeroDivisionError: division by zero (traceback in {sweep / '1-astg-s0' / 'train.out'})")
    assert lines[-2].startswith("astg-train: job 2 (") and "model.spatial_layer=broken" in lines[-2]
    assert lines[-2].endswith("ZeroDivisionError: division by zero (traceback in the job's output above)")
    log = (sweep / "1-astg-s0" / "train.out").read_text()
    assert "Traceback (most recent call last)" in log and "return 1 / 0" in log
    assert not (sweep / "1-astg-s0" / "summary.json").exists() and not (sweep / "2-astg-s0").exists()
    assert (sweep / "0-astg-s0" / "summary.json").exists()


@pytest.mark.slow
def test_a_sweep_reports_only_its_own_failures_and_a_dry_run_leaves_the_sweep_folder_as_it_was(tmp_path):
    """Job 0 of a first sweep fails (bad input); a second sweep into the same folder, whose job 0 is
    fine, exits 0: an earlier sweep's failure records are not this one's. A dry run into that folder keeps
    its multirun.yaml byte for byte, touches no failure record, and reports its own failing job; a dry run
    into a new folder leaves no folder."""
    sweep = tmp_path / "sweep"
    args = [*TRAIN, "-m", "experiment=smoke", "model=rgl", "eval.episodes=0", "algorithm.rl_episodes=2",
            f"hydra.sweep.dir={sweep}", "hydra.sweep.subdir=run"]
    failed = subprocess.run([*args, "env.robot.radius=9"], env=ENV, capture_output=True, text=True, timeout=300)
    assert failed.returncode == 2 and "astg-train: 1 job(s) of the sweep failed: [0]" in failed.stderr
    fine = subprocess.run([*args, "env.robot.radius=0.3"], env=ENV, capture_output=True, text=True, timeout=300)
    assert fine.returncode == 0, fine.stderr[-2000:]
    record = (sweep / "multirun.yaml").read_bytes()
    assert b"env.robot.radius=0.3" in record
    dry = subprocess.run([TRAIN[0], *TRAIN[1:3], "--dry-run", *args[3:], "env.robot.radius=9"], env=ENV,
                         capture_output=True, text=True, timeout=300)
    assert dry.returncode == 2 and "astg-train: 1 job(s) of the sweep failed: [0]" in dry.stderr
    assert (sweep / "multirun.yaml").read_bytes() == record
    assert sorted(p.name for p in sweep.iterdir()) == ["multirun.yaml", "run"]
    new = tmp_path / "new"
    planned = subprocess.run([TRAIN[0], *TRAIN[1:3], "--dry-run", *args[3:-2], f"hydra.sweep.dir={new}"], env=ENV,
                             capture_output=True, text=True, timeout=300)
    assert planned.returncode == 0 and "would start a fresh run" in planned.stdout, planned.stderr[-2000:]
    assert not new.exists()


@pytest.mark.slow
def test_astg_train_help_is_a_short_usage_with_examples_first(tmp_path):
    """Issue #45 item 4: --help was Hydra's 156-line config dump; now usage and examples first, every
    config group's options, and the whole config behind --cfg job."""
    out = subprocess.run([*TRAIN, "--help"], env=ENV, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith("astg-train: train a crowd-navigation policy") and len(lines) < 60
    assert lines.index("== Examples ==") < lines.index("== Config groups (group=option) ==")
    assert any(line.startswith("model: astg, astg_spatial") for line in lines)
    assert "astg-train --cfg job" in out.stdout and "_target_" not in out.stdout  # no config dump
