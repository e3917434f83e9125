"""Model registry and factory: a model is a config dataclass plus a builder.

    model = make_model("astg")                                   # SPEC defaults
    model = make_model("astg", spatial_layer="gatv2")            # swap a layer by config key
    model = make_model(load_model_config("sarl"))                # from configs/model/sarl.yaml

Add a model: a config dataclass (with ``validate``), a builder returning a TensorDictModule that
writes "state_value", and a :func:`register_model` call. A builder that also takes ``heading: bool``
serves a unicycle robot (``env.robot.kinematics=unicycle``), whose heading it should read.
"""

from __future__ import annotations

import dataclasses
import inspect
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from tensordict.nn import TensorDictModuleBase

from astg_rl.config import ConfigError, load_group_yaml, register_schema, typed
from astg_rl.models.astg import ASTGConfig, make_astg
from astg_rl.models.cadrl import CADRLConfig, make_cadrl
from astg_rl.models.lstm_rl import LSTMRLConfig, make_lstm_rl
from astg_rl.models.rgl import RGLConfig, make_rgl
from astg_rl.models.sarl import OMSARLConfig, SARLConfig, make_om_sarl, make_sarl
from astg_rl.models.sgdqn import SGDQNConfig, make_sgdqn


@dataclass
class ModelEntry:
    config: type
    build: Callable[[Any], TensorDictModuleBase]
    defaults: dict = field(default_factory=dict)  # config values that define this entry (ablations)


MODELS: dict[str, ModelEntry] = {
    "astg": ModelEntry(ASTGConfig, make_astg),
    "astg_spatial": ModelEntry(ASTGConfig, make_astg, {"branches": ("spatial",)}),
    "astg_temporal": ModelEntry(ASTGConfig, make_astg, {"branches": ("temporal",)}),
    "sarl": ModelEntry(SARLConfig, make_sarl),
    "rgl": ModelEntry(RGLConfig, make_rgl),
    "sgdqn": ModelEntry(SGDQNConfig, make_sgdqn),
    "cadrl": ModelEntry(CADRLConfig, make_cadrl),  # CrowdNav's other value networks (issue #22)
    "lstm_rl": ModelEntry(LSTMRLConfig, make_lstm_rl),
    "om_sarl": ModelEntry(OMSARLConfig, make_om_sarl),
}
for _entry in MODELS.values():  # each model's config dataclass: its section's schema in Hydra's ConfigStore
    register_schema(_entry.config)


def register_model(name: str, config: type, build: Callable[[Any], TensorDictModuleBase], **defaults) -> None:
    MODELS[name] = ModelEntry(register_schema(config), build, defaults)  # the schema of its section, in Hydra's ConfigStore


def model_config(name: str | Mapping[str, Any], **overrides: Any) -> tuple[str, Any]:
    """(registry name, validated config dataclass) from a name or a mapping with a ``name`` key."""
    data = {"name": name} if isinstance(name, str) else dict(name)
    data.update(overrides)
    model_name = data.pop("name", None)
    if model_name not in MODELS:
        raise ConfigError(f"model.name: unknown model {model_name!r}; known: {sorted(MODELS)}")
    entry = MODELS[model_name]
    cfg = typed(entry.config, {**entry.defaults, **data}, prefix="model")
    cfg.validate()
    return model_name, cfg


def make_model(name: str | Mapping[str, Any], action_count: int | None = None, kinematics: str = "holonomic",
               **overrides: Any) -> TensorDictModuleBase:
    """Builds a registered model from its name or config mapping, with keyword overrides.

    ``action_count`` is the env's number of discrete actions; a model with an ``n_actions`` key left
    at None (SG-DQN's Q-head) takes it from there. ``kinematics`` is the env's robot
    (``env.robot.kinematics``): for a unicycle the builder is called with ``heading=True`` and the model
    reads the robot's heading (CrowdNav's θ); a builder without that argument is refused.
    """
    model_name, cfg = model_config(name, **overrides)
    if action_count is not None and getattr(cfg, "n_actions", False) is None:
        cfg = dataclasses.replace(cfg, n_actions=action_count)
    build = MODELS[model_name].build
    if kinematics == "holonomic":
        return build(cfg)
    if "heading" not in inspect.signature(build).parameters:
        raise ConfigError(f"model.name: {model_name!r} cannot read a unicycle robot's heading (its builder takes no "
                          f"heading argument); use env.robot.kinematics=holonomic")
    return build(cfg, heading=True)


def load_model_config(name_or_path: str) -> dict[str, Any]:
    """A model config mapping from ``configs/model/<name>.yaml`` or a YAML path."""
    return load_group_yaml("model", name_or_path)


def parameter_count(module) -> int:
    return sum(p.numel() for p in module.parameters())
