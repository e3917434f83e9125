"""Every default has one home, its shipped YAML (commented, what Hydra composes); the config dataclasses
declare the types and take their defaults from it (``defaults_from_yaml``, issue #20). These tests hold
the two in step key by key, both ways, and check that a YAML missing a field, or holding a key that is no
field, is refused when the dataclass is made."""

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


def test_a_dataclass_takes_its_defaults_from_its_yaml_and_refuses_a_gap(tmp_path, monkeypatch):
    """defaults_from_yaml: each field without a default in code takes the YAML's value (typed: a list
    becomes a tuple, an int a float), inherited fields included; a field the YAML lacks, or a key that is
    no field, is one line naming the file and the keys."""
    import astg_rl.config as config
    from astg_rl.config import ConfigError, defaults_from_yaml

    monkeypatch.setattr(config, "CONFIG_DIR", tmp_path)
    (tmp_path / "base.yaml").write_text("size: 3\nwidths: [1, 2]\nsub: {rate: 1}\n")

    @dataclasses.dataclass
    @defaults_from_yaml("base.yaml", "sub")
    class Rate:
        rate: float

    @dataclasses.dataclass
    @defaults_from_yaml("base.yaml", ignore=("sub",))
    class Base:
        size: int
        widths: tuple[int, ...]

    made = Base()
    assert made.size == 3 and made.widths == (1, 2) and Rate().rate == 1.0 and isinstance(Rate().rate, float)
    (tmp_path / "child.yaml").write_text("size: 5\nwidths: [4]\nextra: true\n")

    @dataclasses.dataclass
    @defaults_from_yaml("child.yaml")
    class Child(Base):
        extra: bool

    assert (Child().size, Child().widths, Child().extra) == (5, (4,), True)
    (tmp_path / "gap.yaml").write_text("size: 3\nwidht: [1]\n")
    with pytest.raises(ConfigError, match=r"^gap.yaml: no value for widths \(the YAML holds every default of Gap\)$"):
        @dataclasses.dataclass
        @defaults_from_yaml("gap.yaml")
        class Gap:
            size: int
            widths: tuple[int, ...]
    (tmp_path / "more.yaml").write_text("size: 3\nwidht: [1]\n")
    with pytest.raises(ConfigError, match=r"^more.yaml: widht is no field of More$"):
        @dataclasses.dataclass
        @defaults_from_yaml("more.yaml")
        class More:
            size: int


def test_each_key_added_later_holds_the_default_of_today():
    """KEYS_ADDED (one table, read by resume, sweeps and the suite's job keys) says which value runs had
    before each key existed; that is today's default of the key, or an old config would change meaning."""
    from astg_rl.learning.config import leaves, train_config, typed_mapping
    from astg_rl.run_files import KEYS_ADDED

    data = {"env": {}, "model": {"name": "astg"}, "algorithm": {"name": "deep_v"}}
    today = leaves(plain(typed_mapping(data, train_config(data))))
    assert {key: today[key] for key in KEYS_ADDED} == KEYS_ADDED
