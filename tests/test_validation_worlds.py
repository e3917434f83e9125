"""Issue #42 item 2: validation on more than the training world, and a best-checkpoint rule that reads
all of them (keys; the SPEC's rule stays the default)."""

from __future__ import annotations

import csv
import math

import pytest
from hydra import compose, initialize_config_dir

from astg_rl.checkpoint import load_checkpoint
from astg_rl.config import CONFIG_DIR, ConfigError
from astg_rl.learning.train import train
from astg_rl.run_files import validation_score
from astg_rl.run_files import VAL_PREFIX


def compose_cfg(*overrides):
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        return compose("train", overrides=["experiment=smoke", "model=rgl", *overrides])


def test_the_worst_success_rule_reads_every_world_and_the_default_only_the_training_world():
    worlds = {"": {"success": 0.9, "discounted_return": 0.4}, "15": {"success": 0.6, "discounted_return": 0.2}}
    assert validation_score(worlds, "training_world") == worlds[""]
    score = validation_score(worlds, "worst_success")
    assert score["success"] == 0.6 and score["discounted_return"] == pytest.approx(0.3) and score["success/15"] == 0.6


@pytest.mark.slow
def test_a_run_validates_on_the_listed_columns_and_keeps_the_checkpoint_best_in_the_worst(tmp_path, capsys):
    run_dir = tmp_path / "run"
    train(compose_cfg("algorithm.val_scenarios=[15,20]", "algorithm.best_by=worst_success", f"run_dir={run_dir}",
                      "eval.episodes=0"), run_dir)
    with open(run_dir / "log.csv") as f:
        rows = list(csv.DictReader(f))
    # issue #45 item 3: each validation is printed as it happens, with the numbers log.csv holds
    out = capsys.readouterr().out
    assert "imitation: 4 ORCA demonstrations collected in " in out  # experiment=smoke's il_episodes
    printed = [line for line in out.splitlines() if line.startswith("validation at RL episode")]
    steps = sorted({int(r["step"]) for r in rows if r["key"] == f"{VAL_PREFIX}success"})
    assert [int(line.split()[4].rstrip(":")) for line in printed] == steps and steps
    logged = {(int(r["step"]), r["key"]): float(r["value"]) for r in rows}

    def seconds(t: float) -> str:
        return "–" if math.isnan(t) else f"{t:.1f} s"

    for line, step in zip(printed, steps):
        expected = "; ".join(f"{f'[{c}] ' if c else ''}success {logged[step, f'{VAL_PREFIX}{c}{sep}success']:.2f}, "
                             f"t_weighted {seconds(logged[step, f'{VAL_PREFIX}{c}{sep}t_weighted'])}"
                             for c, sep in (("", ""), ("15", "/"), ("20", "/")))
        assert line.startswith(f"validation at RL episode {step}: {expected}; "), line
    assert printed[0].endswith("; best.pt")  # the first validation always makes best.pt
    keys = {r["key"] for r in rows}
    assert {f"{VAL_PREFIX}success", f"{VAL_PREFIX}15/success", f"{VAL_PREFIX}20/success"} <= keys
    best = load_checkpoint(run_dir / "best.pt")["best"]
    at = [r for r in rows if int(r["step"]) == best["episode"]]
    success = {r["key"]: float(r["value"]) for r in at if r["key"].endswith("success")}
    assert best["success"] == pytest.approx(min(success[f"{VAL_PREFIX}success"], success[f"{VAL_PREFIX}15/success"],
                                                success[f"{VAL_PREFIX}20/success"]), abs=1e-6)


@pytest.mark.parametrize("override, message", [
    ("algorithm.val_scenarios=[25]", "algorithm.val_scenarios: unknown ['25']; known suite columns:"),
    ("algorithm.val_scenarios=[15,15]", "algorithm.val_scenarios: a column listed twice"),
    ("algorithm.best_by=best", "algorithm.best_by: unknown rule 'best'"),
])
def test_a_bad_validation_key_is_refused_in_one_line_before_anything_runs(override, message, tmp_path):
    with pytest.raises(ConfigError) as err:
        train(compose_cfg(override, f"run_dir={tmp_path / 'run'}"), tmp_path / "run")
    assert str(err.value).startswith(message) and "\n" not in str(err.value)
    assert not (tmp_path / "run").exists()
