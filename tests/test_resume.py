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
from astg_rl.config import CONFIG_DIR
from astg_rl.learning.train import train

train_module = sys.modules["astg_rl.learning.train"]

# ε stays high (exploration draws every step), several RL checkpoints and validations, a final test
ARGS = ["experiment=smoke", "model=sarl", "algorithm.rl_episodes=24", "algorithm.updates_per_episode=6",
        "algorithm.epsilon_decay_episodes=1000", "algorithm.val_every_episodes=8", "checkpoint_every_episodes=4",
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
    elif where.endswith(("collect_s", "update_s", "csv_bytes")):
        pass  # timings (and the CSV's byte size, which holds the wall times) differ
    else:
        assert a == b, where


def _rows(storage, used):
    """The first ``used`` rows of every tensor of a (nested) storage state dict."""
    if isinstance(storage, torch.Tensor):
        return storage[:used]
    return {k: _rows(v, used) for k, v in storage.items()}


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


def _crash_in_round(monkeypatch, n):
    """Crashes in the n-th collection round, when its data reach the replay buffer (once per round)."""
    calls = {"n": 0}

    def nth_round():
        calls["n"] += 1
        return calls["n"] == n

    original = train_module.make_buffer

    def buffer_that_crashes(cfg):
        buffer = original(cfg)
        extend = buffer.extend

        def crashing_extend(data):
            if nth_round():
                raise Crash("extend")
            return extend(data)

        buffer.extend = crashing_extend
        return buffer

    monkeypatch.setattr(train_module, "make_buffer", buffer_that_crashes)


def _after_imitation(monkeypatch):
    _crash_in_round(monkeypatch, 1)  # the IL checkpoint exists, no RL checkpoint yet


def _between_rl_checkpoints(monkeypatch):
    _crash_in_round(monkeypatch, 3)  # rounds of 4 episodes: after the RL checkpoints at 4 and 8


def _during_validation(monkeypatch):
    calls = {"n": 0}

    def second_validation(cfg, make_policy, episodes, phase, *rest):
        calls["n"] += phase == "val"
        return phase == "val" and calls["n"] == 2

    crash_when(monkeypatch, "evaluate_policy", second_validation)


def _during_final_test(monkeypatch):
    crash_when(monkeypatch, "evaluate_policy", lambda cfg, make_policy, episodes, phase, *rest: phase == "test")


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
    for key in ("model", "loss", "optim", "target_copy", "counters", "best", "torch_rng", "actor_rng",
                "env_counters"):
        assert_same_tensors(a[key], b[key], key)
    stored_a, stored_b = a["buffer"].pop("_storage"), b["buffer"].pop("_storage")
    assert_same_tensors(a["buffer"], b["buffer"], "buffer")
    used = stored_a["_len"]  # the storage is allocated at full size; rows past its length are never written
    assert used == stored_b["_len"] and used > 0
    assert_same_tensors(_rows(stored_a["_storage"], used), _rows(stored_b["_storage"], used), "buffer rows")
    assert_same_tensors(load_checkpoint(uninterrupted / "best.pt")["model"], load_checkpoint(run_dir / "best.pt")["model"])
    assert log_rows(uninterrupted) == log_rows(run_dir)
    assert summary(uninterrupted) == summary(run_dir)
