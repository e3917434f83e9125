"""config.typed: OmegaConf types the sections, with the contract's strictness and one-line messages
(a bool is no number, a number is finite, "yes" is no bool, a list stands for a tuple)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from astg_rl.config import ConfigError
from astg_rl.envs.config import EnvConfig, load_env_config
from astg_rl.learning.config import train_config
from astg_rl.models.factory import model_config


@pytest.mark.parametrize("data,message", [
    ({"robot": {"start": {"a": 1}}}, "env.robot.start: must be a list of 2 numbers or null, got {'a': 1}"),
    ({"robot": {"start": [1, 2, 3]}}, "env.robot.start: must be a list of 2 numbers or null, got [1, 2, 3]"),
    ({"robot": {"start": [1, "a"]}}, "env.robot.start: must be a list of 2 numbers or null, got [1, 'a']"),
    ({"time_step": float("nan")}, "env.time_step: must be a number, got nan"),
    ({"time_step": True}, "env.time_step: must be a number, got True"),
    ({"time_step": "0.25"}, "env.time_step: must be a number, got '0.25'"),
    ({"n_dynamic": 2.5}, "env.n_dynamic: must be an integer or null, got 2.5"),
    ({"robot": {"visible": "yes"}}, "env.robot.visible: must be true or false, got 'yes'"),
    ({"robot": 3}, "env.robot: expected a mapping, got int"),
    ({"robot": {"radious": 1}}, "env.robot.radious: unknown key; known keys: "),
    ({"seed": None}, "env.seed: must be an integer, got None"),
])
def test_a_bad_env_value_is_one_line_naming_its_key(data, message):
    with pytest.raises(ConfigError) as err:
        EnvConfig.from_dict(data)
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


def test_values_are_typed_as_declared():
    cfg = EnvConfig.from_dict({"time_limit": 20, "robot": {"start": [0, -3]}, "time_step": np.float64(0.5)})
    assert cfg.time_limit == 20.0 and isinstance(cfg.time_limit, float) and cfg.time_step == 0.5
    assert cfg.robot.start == (0.0, -3.0) and cfg.human.v_pref_range == (0.5, 1.5)  # tuples, as declared
    assert EnvConfig(time_limit=20).time_limit == 20.0 and isinstance(EnvConfig(time_limit=20).time_limit, float)
    with pytest.raises(ConfigError, match=r"^env.n_dynamic: must be an integer or null, got np.int64\(5\)$"):
        EnvConfig.from_dict({"n_dynamic": np.int64(5)})


def test_a_resolved_string_is_taken_as_it_is_and_dotted_overrides_nest():
    data = {"env": {}, "model": {"name": "astg"}, "algorithm": {"name": "deep_v"}, "logger": {"project": "p${x}"}}
    assert train_config(data).logger.project == "p${x}"
    assert load_env_config("train_mix", {"robot.radius": 0.4, "n_dynamic": 7}).robot.radius == 0.4
    with pytest.raises(ConfigError, match=r"^env.robot.radius: 'robot' is both a key and a group of keys$"):
        load_env_config("default", {"robot": 1, "robot.radius": 0.3})
    with pytest.raises(ConfigError, match=r"^env.scenario: unknown scenario 'a\$\{b\}'; known: "):
        load_env_config("default", {"scenario": "a${b}"})  # an override's string is taken as it is


@pytest.mark.parametrize("data,message", [
    ({"name": "astg", "value_mlp": [1.5]}, "model.value_mlp: must be an integer, got 1.5"),
    ({"name": "astg", "layer_kwargs": [1]}, "model.layer_kwargs: must be a mapping, got [1]"),
    ({"name": "astg", "branches": {"a": 1}}, "model.branches: must be a list of strings, got {'a': 1}"),
])
def test_a_bad_model_value_is_one_line(data, message):
    with pytest.raises(ConfigError, match=f"^{__import__('re').escape(message)}$"):
        model_config(data)


def test_the_sections_schemas_are_in_hydras_config_store_and_a_user_config_extends_one(tmp_path):
    """typed() merges into the schema each registry stored in Hydra's ConfigStore; a Hydra user's own YAML
    can start from one by name (its defaults list) and composes to a checked, typed EnvConfig."""
    from hydra import compose, initialize_config_dir
    from hydra.core.config_store import ConfigStore
    from omegaconf import OmegaConf

    from astg_rl.config import schema_name
    from astg_rl.learning.algorithms import DeepVConfig
    from astg_rl.models.astg import ASTGConfig

    stored = ConfigStore.instance().repo
    for cls in (EnvConfig, DeepVConfig, ASTGConfig):
        assert f"{schema_name(cls)}.yaml" in stored
    (tmp_path / "mine.yaml").write_text(f"defaults: [{schema_name(EnvConfig)}, _self_]\nn_dynamic: 7\n")
    with initialize_config_dir(config_dir=str(tmp_path), version_base="1.3"):
        cfg = OmegaConf.to_object(compose("mine"))
        with pytest.raises(Exception, match="n_dynamic"):
            compose("mine", overrides=["n_dynamic=abc"])  # the schema types the user's value
    assert isinstance(cfg, EnvConfig) and cfg.n_dynamic == 7 and cfg.time_step == 0.25


@pytest.mark.parametrize("key", ["algorithm.rl_episodes", "algorithm.il_episodes", "algorithm.val_episodes",
                                 "algorithm.batch_size", "algorithm.updates_per_episode", "eval.episodes"])
def test_a_count_no_run_could_finish_is_refused_naming_its_key(key):
    from hydra import compose, initialize_config_dir

    from astg_rl.config import CONFIG_DIR
    from astg_rl.learning.config import train_config
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        cfg = compose("train", overrides=["experiment=smoke", f"{key}=1000000000000"])
    with pytest.raises(ConfigError, match=rf"^{re.escape(key)}: must be at most [\d,]+ \(a run that could not finish\), got 1,000,000,000,000$"):
        train_config({**OmegaConf.to_container(cfg, resolve=True), "resume": None})


def test_env_seed_is_the_runs_seed_or_refused():
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from astg_rl.config import CONFIG_DIR

    def typed_with(*overrides):
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
            cfg = compose("train", overrides=["experiment=smoke", *overrides])
        return train_config({**OmegaConf.to_container(cfg, resolve=True), "resume": None})

    assert typed_with("seed=3").env.seed == 3
    assert typed_with("seed=3", "env.seed=3").env.seed == 3
    with pytest.raises(ConfigError, match=r"^env.seed: a run's training worlds are seeded by its seed \(seed=3\); set seed=5 instead"):
        typed_with("seed=3", "env.seed=5")


@pytest.mark.slow
def test_every_config_name_astg_train_lists_is_usable():
    """Issue #45: a group option that `astg-train --help` lists (then algorithm=fast_scaling) failed as
    "unknown algorithm None"; every option of every group now composes and passes train_config."""
    from pathlib import Path

    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from astg_rl.config import CONFIG_DIR
    from astg_rl.learning.config import train_config

    options = [(group, path.stem) for group in ("algorithm", "env", "experiment", "logger", "model")
               for path in sorted((Path(CONFIG_DIR) / group).glob("*.yaml"))]
    assert len(options) > 30
    for group, name in options:
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
            cfg = compose("train", overrides=[f"{group}={name}"])
        train_config({**OmegaConf.to_container(cfg, resolve=True), "resume": None})
