"""The config a default ``astg-train`` composes holds the SPEC's numbers (SPEC §1-3, written out here from
the SPEC, not read from the YAMLs): a shipped YAML whose default drifts from the SPEC fails here, whatever
its dataclass says (test_config_agreement holds the YAMLs and the dataclasses in step, key by key)."""

from __future__ import annotations

import math

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from astg_rl.config import CONFIG_DIR
from astg_rl.learning.config import train_config

SPEC_ENV = {  # SPEC §1.1, §1.2, §1.4, §1.5, §1.6, and the training world of §2 (5 dynamic + 2 static)
    "scenario": "train_mix", "n_dynamic": 5, "n_static": 2, "time_step": 0.25, "time_limit": 25.0,
    "circle_radius": 4.0, "discomfort_dist": 0.2, "history": 4, "n_speeds": 5, "n_headings": 16,
    "robot.radius": 0.3, "robot.v_pref": 1.0, "robot.visible": False, "robot.kinematics": "holonomic",
    "human.radius": 0.3, "human.v_pref": 1.0, "human.policy": "orca",
    "orca.neighbor_dist": 10.0, "orca.max_neighbors": 10, "orca.time_horizon": 5.0, "orca.time_horizon_obst": 5.0,
    "orca.radius_margin": 0.01, "reward.kind": "crowdnav", "reward.success": 1.0, "reward.collision": -0.25,
    "reward.discomfort_scale": 0.5, "reward.timeout": 0.0, "reward.progress": 0.0,
    "placement.start_noise": 0.5, "placement.clearance": 0.2, "placement.static_disk_radius": 3.0,
    "placement.group_disk_radius": 1.5, "placement.jitter": 0.05, "placement.row_spacing": 0.7,
    "placement.row_gap": 1.5, "placement.concave_radius": 1.2,
}
SPEC_DEEP_V = {  # SPEC §2 (ASTG's schedule is Deep V-learning's)
    "gamma": 0.9, "planner": "value", "il_episodes": 3000, "il_epochs": 50, "il_lr": 0.01, "il_safety_space": 0.15,
    "rl_episodes": 10000, "lr": 0.001, "rl_optimizer": "adam", "batch_size": 100, "updates_per_episode": 100,
    "buffer_size": 100000, "target_update_episodes": 50, "epsilon_start": 0.5, "epsilon_end": 0.1,
    "epsilon_decay_episodes": 4000, "val_every_episodes": 1000, "val_episodes": 100,
}
SPEC_SCHEDULES = {  # SPEC §3: what each baseline's schedule changes
    "rgl": {"il_episodes": 2000, "target_update_episodes": 1000},
    "sgdqn": {"imitation": False, "updates_per_episode": 50, "target_update_episodes": 500, "planner": "q_topk",
              "top_k": 10},
}


def composed(*overrides: str):
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        return train_config(OmegaConf.to_container(compose("train", overrides=list(overrides)), resolve=True))


def value(section, dotted: str):
    for part in dotted.split("."):
        section = getattr(section, part)
    return section


def test_a_default_run_composes_the_spec_world_and_schedule():
    cfg = composed()
    assert {key: value(cfg.env, key) for key in SPEC_ENV} == SPEC_ENV
    assert cfg.env.robot_start == (0.0, -4.0) and cfg.env.robot_goal == (0.0, 4.0)
    assert cfg.env.max_steps == 100 and cfg.env.action_count == 81  # SPEC §1.1, §1.5
    assert cfg.env.robot.rotation_constraint == pytest.approx(math.pi / 3)
    assert {key: value(cfg.algorithm, key) for key in SPEC_DEEP_V} == SPEC_DEEP_V
    assert cfg.eval.episodes == 200 and cfg.seed == 0


@pytest.mark.parametrize("model", sorted(SPEC_SCHEDULES))
def test_each_baseline_composes_its_spec_schedule(model):
    cfg = composed(f"model={model}")
    assert {key: value(cfg.algorithm, key) for key in SPEC_SCHEDULES[model]} == SPEC_SCHEDULES[model]


def test_the_check_can_fail(tmp_path):
    """A copy of the configs with one drifted default composes a run that this test's comparison rejects."""
    import shutil

    shutil.copytree(CONFIG_DIR, tmp_path / "configs")
    default = tmp_path / "configs" / "env" / "default.yaml"
    default.write_text(default.read_text().replace("time_step: 0.25 ", "time_step: 0.5  "))
    with initialize_config_dir(config_dir=str(tmp_path / "configs"), version_base="1.3"):
        drifted = compose("train")
    assert drifted.env.time_step == 0.5 != SPEC_ENV["time_step"]
