"""Every default is written twice, in a config dataclass (typed, validated) and in its shipped YAML
(commented, what Hydra composes): this test holds the two in step, key by key, both ways (issue #20)."""

from __future__ import annotations

import dataclasses

import pytest
import yaml

from astg_rl.config import CONFIG_DIR, read_yaml
from astg_rl.envs.config import EnvConfig
from astg_rl.learning.algorithms import ALGORITHMS
from astg_rl.learning.config import LoggerConfig, TrainConfig
from astg_rl.models.factory import MODELS


def defaults(cls) -> dict:
    """A dataclass's defaults as plain data (nested dataclasses as dicts, tuples as lists)."""
    out = {}
    for f in dataclasses.fields(cls):
        value = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        out[f.name] = plain(dataclasses.asdict(value) if dataclasses.is_dataclass(value) else value)
    return out


def plain(value):
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    return value


def disagreements(where: str, shipped: dict, coded: dict) -> list[str]:
    found = []
    for key in sorted(set(shipped) | set(coded)):
        if key not in shipped:
            found.append(f"{where}.{key}: in the dataclass ({coded[key]!r}), not in the YAML")
        elif key not in coded:
            found.append(f"{where}.{key}: in the YAML, not in the dataclass")
        elif isinstance(coded[key], dict) and isinstance(shipped[key], dict):
            found += disagreements(f"{where}.{key}", shipped[key], coded[key])
        elif plain(shipped[key]) != coded[key]:
            found.append(f"{where}.{key}: YAML {shipped[key]!r}, dataclass {coded[key]!r}")
    return found


TRAIN_GROUPS = {"defaults", "hydra", "env", "model", "algorithm", "logger", "experiment"}
CASES = [("env", CONFIG_DIR / "env" / "default.yaml", lambda: defaults(EnvConfig)),
         ("logger", CONFIG_DIR / "logger" / "csv.yaml", lambda: defaults(LoggerConfig))]
CASES += [(f"algorithm {name}", CONFIG_DIR / "algorithm" / f"{name}.yaml", lambda name=name: defaults(ALGORITHMS[name].config))
          for name in ("deep_v", "double_dqn")]
CASES += [(f"model {name}", CONFIG_DIR / "model" / f"{name}.yaml",
           lambda name=name: {"name": name, **defaults(MODELS[name].config), **plain(MODELS[name].defaults)})
          for name in sorted(MODELS)]


@pytest.mark.parametrize("where,path,coded", CASES, ids=[c[0] for c in CASES])
def test_a_shipped_yaml_and_its_dataclass_hold_the_same_defaults(where, path, coded):
    assert disagreements(where, read_yaml(path), coded()) == []


def test_train_yaml_and_train_config_hold_the_same_defaults():
    shipped = {k: v for k, v in yaml.safe_load((CONFIG_DIR / "train.yaml").read_text()).items() if k not in TRAIN_GROUPS}
    coded = {k: v for k, v in defaults(TrainConfig).items() if k not in TRAIN_GROUPS}
    shipped.pop("run_dir")  # an interpolation (a fresh folder per run); the dataclass holds the resolved path
    coded.pop("run_dir")
    assert disagreements("train", shipped, coded) == []


def test_the_check_finds_a_drifted_default():
    assert disagreements("env", {"time_step": 0.5, "extra": 1}, {"time_step": 0.25, "seed": 0}) == [
        "env.extra: in the YAML, not in the dataclass", "env.seed: in the dataclass (0), not in the YAML",
        "env.time_step: YAML 0.5, dataclass 0.25"]
