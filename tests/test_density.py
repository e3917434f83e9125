"""Issue #42 item 3: a training world whose batch mixes crowd sizes (scenario density_mix), as masks."""

from __future__ import annotations

import pytest
import torch

from astg_rl import CrowdNavEnv
from astg_rl.config import ConfigError
from astg_rl.envs.crowd_nav import make_env_config
from astg_rl.envs.scenarios import PlacementError
from astg_rl.envs.state import HUMAN, ROBOT


def counts(td):
    mask, static = td.get(("humans", "mask")), td.get(("humans", "static"))
    return (mask & ~static).sum(-1), (mask & static).sum(-1)


def test_each_world_draws_its_crowd_from_the_ranges_in_slots_of_their_maxima():
    env = CrowdNavEnv(batch_size=64, scenario="density_mix", density={"dynamic": (5, 20), "static": (0, 8)})
    td = env.reset()
    dynamic, static = counts(td)
    assert td.get(("humans", "state")).shape[-2] == 28  # 20 dynamic slots, then 8 static
    assert dynamic.min() >= 5 and dynamic.max() <= 20 and static.min() >= 0 and static.max() <= 8
    assert len(set(dynamic.tolist())) > 5 and len(set(static.tolist())) > 3  # one batch, many densities
    mask = td.get(("humans", "mask"))
    slot = torch.arange(28)
    assert torch.equal(mask[:, :20], slot[:20] < dynamic[:, None])  # the drawn humans fill the first slots
    assert torch.equal(mask[:, 20:], slot[:8] < static[:, None])


def test_the_same_seed_gives_the_same_mixed_worlds():
    a = CrowdNavEnv(batch_size=8, scenario="density_mix", seed=3).reset()
    b = CrowdNavEnv(batch_size=8, scenario="density_mix", seed=3).reset()
    c = CrowdNavEnv(batch_size=8, scenario="density_mix", seed=4).reset()
    for key in (("humans", "state"), ("humans", "mask")):
        assert torch.equal(a.get(key), b.get(key))
    assert not torch.equal(a.get(("humans", "mask")), c.get(("humans", "mask")))


def test_empty_slots_neither_move_nor_count_in_the_robots_distances():
    """A slot a world leaves empty sits at the origin, on the robot's straight path: it must not be met."""
    env = CrowdNavEnv(batch_size=32, scenario="density_mix", density={"dynamic": (0, 0), "static": (1, 3)},
                      action_mode="continuous")
    td = env.reset()
    start = td.get(("humans", "state")).clone()
    empty_met = torch.zeros(32, dtype=torch.bool)
    for _ in range(24):  # the robot walks 1 m/s from (0, -4) through the origin
        robot = td.get(("robot", "state"))
        to_goal = robot[:, ROBOT.goal] - robot[:, ROBOT.pos]
        td.set("action", to_goal / to_goal.norm(dim=-1, keepdim=True).clamp(min=1e-6))
        stepped = env.step(td).get("next")
        mask, humans = stepped.get(("humans", "mask")), stepped.get(("humans", "state"))
        assert torch.equal(humans[~mask], start[~mask])  # empty slots stay as they were
        gap = ((humans[..., HUMAN.pos] - stepped.get(("robot", "state"))[:, None, ROBOT.pos]).norm(dim=-1)
               - humans[..., HUMAN.radius_index] - env.cfg.robot.radius)
        real = torch.where(mask, gap, torch.full_like(gap, float("inf"))).amin(-1, keepdim=True)
        empty = torch.where(~mask, gap, torch.full_like(gap, float("inf"))).amin(-1, keepdim=True)
        d_min = stepped.get(("info", "d_min"))  # the closest approach during the step: at most the end's gap
        assert (d_min <= real + 1e-5).all()
        near_empty_only = (empty < 0) & (real > 1.0)  # overlapping an empty slot, far from everyone real
        assert (d_min[near_empty_only] > 0.4).all()  # the step's approach is not the empty slot's overlap
        empty_met |= near_empty_only.squeeze(-1)
        td = stepped
    assert empty_met.any()  # the test did walk through empty slots


@pytest.mark.parametrize("overrides, message", [
    ({"density": {"dynamic": (5,), "static": (0, 8)}}, "env.density.dynamic: must be a list of 2 integers"),
    ({"density": {"dynamic": (10, 5), "static": (0, 8)}}, "env.density.dynamic: must be [lowest, highest] with 0 <="),
    ({"density": {"dynamic": (0, 0), "static": (0, 0)}}, "env.density: both ranges are [0, 0]"),
    ({"n_dynamic": 10}, "env.n_dynamic: scenario 'density_mix' draws its crowd sizes from env.density.dynamic"),
])
def test_a_bad_range_is_refused_in_one_line_naming_the_key(overrides, message):
    with pytest.raises(ConfigError) as err:
        make_env_config(scenario="density_mix", **overrides)
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


def test_a_largest_crowd_that_cannot_be_placed_is_refused_before_anything_runs():
    with pytest.raises(PlacementError, match=r"^env.density: the largest crowd, 80 dynamic and 8 static humans, "
                                             r"cannot be placed"):
        CrowdNavEnv(batch_size=2, scenario="density_mix", density={"dynamic": (5, 80), "static": (0, 8)})


@pytest.mark.slow
def test_a_model_trains_on_mixed_densities(tmp_path):
    from hydra import compose, initialize_config_dir

    from astg_rl.config import CONFIG_DIR
    from astg_rl.learning.train import train

    run_dir = tmp_path / "run"
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        cfg = compose("train", overrides=["experiment=smoke", "model=astg", "env=density_mix", f"run_dir={run_dir}"])
    summary = train(cfg, run_dir)
    assert summary["episodes"] == 8 and 0.0 <= summary["test"]["success"] <= 1.0


@pytest.mark.slow
def test_the_dense_script_trains_astg_three_seeds_and_sarl_on_every_density(tmp_path):
    import os
    import subprocess
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    out = subprocess.run(["bash", "launch/dense.sh", f"hydra.sweep.dir={tmp_path / 'dense'}"], cwd=repo,
                         env={**os.environ, "DRY_RUN": "1", "WANDB_MODE": "disabled"}, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    planned = sorted(line.split(": ")[0].rsplit("/", 1)[1] for line in out.stdout.splitlines()
                     if "would start a fresh run" in line)
    assert planned == ["astg-s0", "astg-s1", "astg-s2", "sarl-s0"], out.stdout
    assert not any((tmp_path / "dense").glob("*/config.yaml"))  # a dry run writes no run
