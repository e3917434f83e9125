"""The benchmark commands run and print their tables (their figures are measurements, not asserted)."""

from __future__ import annotations

import json
import re

import pytest

from astg_rl.bench import env as bench_env
from astg_rl.bench import models as bench_models
from astg_rl.bench import train as bench_train

pytestmark = pytest.mark.slow  # each runs real work for tens of seconds


def _rows(text: str) -> list[list[str]]:
    return [[c.strip() for c in line.strip("|").split("|")] for line in text.splitlines()
            if line.startswith("|") and not line.startswith("|---")]


def test_bench_env_prints_steps_per_second_per_batch_and_crowd(capsys):
    assert bench_env.main(["--batch", "1", "4", "--humans", "5", "--seconds", "0.05"]) == 0
    rows = _rows(capsys.readouterr().out)
    assert [r[0] for r in rows[1:]] == ["1", "4"] and all(float(r[1].replace(",", "")) > 0 for r in rows[1:])


@pytest.mark.parametrize("view", ["step", "gym", "arrays"])
def test_bench_env_steps_one_world_through_every_view(view, capsys):
    assert bench_env.main(["--view", view, "--batch", "1", "--humans", "5", "20", "--seconds", "0.05", "--json"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [(c["view"], c["humans"]) for c in lines] == [(view, 5), (view, 20)] and all(c["steps_per_s"] > 0 for c in lines)


def test_bench_env_refuses_a_batched_gymnasium_view(capsys):
    with pytest.raises(SystemExit):
        bench_env.main(["--view", "gym", "--batch", "4"])
    assert "--batch 1" in capsys.readouterr().err


def test_bench_models_prices_one_worlds_decision_and_the_growth_with_the_crowd(capsys):
    assert bench_models.main(["--decision", "--models", "astg", "rgl", "--humans", "5", "20", "--repeats", "1"]) == 0
    rows = _rows(capsys.readouterr().out)
    assert [r[0] for r in rows[1:]] == ["astg", "rgl"]  # the shipped checkpoints decide
    assert all(re.fullmatch(r"[\d.]+ \([\d.]+\)", cell) for r in rows[1:] for cell in r[1:])
    assert bench_models.main(["--scaling", "--models", "rgl", "--humans", "5", "10", "--repeats", "1"]) == 0
    rows = _rows(capsys.readouterr().out)
    assert [r[0] for r in rows] == ["n", "env step, one world (µs)", "growth", "rgl decision, one world (ms)",
                                    "growth", "rgl update of 100 (ms)", "growth"]
    assert rows[2][1] == "—" and re.fullmatch(r"-?[\d.]+", rows[2][2])


@pytest.mark.parametrize("flag", ["--updates", "--plain", "--params", "--compile"])
def test_bench_models_times_the_trainers_own_update(flag, capsys):
    models = ["astg"] if flag == "--plain" else ["rgl", "sgdqn"]
    args = ["--models", *models, "--humans", "5", "--repeats", "1", flag]
    if flag == "--compile":
        args = ["--models", "rgl", "--humans", "5", "--repeats", "1", flag]
    assert bench_models.main(args) == 0
    rows = _rows(capsys.readouterr().out)
    assert len(rows) >= 2 and all(re.fullmatch(r"[\d.,]+", cell) for cell in rows[-1][1:] if cell)


def test_bench_train_runs_the_real_trainer_and_extrapolates(capsys):
    assert bench_train.main(["--models", "rgl", "--episodes", "2", "--env-batch", "2"]) == 0
    rows = _rows(capsys.readouterr().out)
    assert rows[1][0] == "rgl" and float(rows[1][5]) > 0  # the full protocol in hours
