"""The model factory: builds a registered model (:mod:`astg_rl.models.registry`) from its config.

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
from typing import Any, Mapping

from astg_rl.config import ConfigError
from astg_rl.models.configs import (  # noqa: F401  (re-exported: their home before models.configs)
    ASTGConfig, CADRLConfig, LSTMRLConfig, OMSARLConfig, RGLConfig, SARLConfig, SGDQNConfig,
)
from astg_rl.models.registry import MODELS, ModelEntry, load_model_config, model_config, register_model  # noqa: F401


def make_model(name: str | Mapping[str, Any], action_count: int | None = None, kinematics: str = "holonomic",
               **overrides: Any):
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


def parameter_count(module) -> int:
    return sum(p.numel() for p in module.parameters())
