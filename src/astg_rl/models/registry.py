"""The model registry: a model is a config dataclass plus a builder (``model.name`` names an entry).

Torch-free: a shipped model's builder is held as :class:`~astg_rl.lazy.Lazy` and imported when a
network is built (:func:`astg_rl.models.factory.make_model`), so :func:`model_config` checks a
``model`` section without importing torch.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

from astg_rl.config import ConfigError, load_group_yaml, register_schema, typed
from astg_rl.lazy import Lazy, Loaded
from astg_rl.models.configs import (
    ASTGConfig, CADRLConfig, LSTMRLConfig, OMSARLConfig, RGLConfig, SARLConfig, SGDQNConfig,
)


class ModelEntry:
    """A registered model: its ``config`` dataclass, its ``build`` (config [, heading=True]) ->
    TensorDictModule writing "state_value" (a callable, or a :class:`Lazy` imported on first use),
    and the config values that define the entry (``defaults``: an ablation's branches)."""

    build = Loaded()

    def __init__(self, config: type, build: Callable[..., Any] | Lazy, defaults: Mapping[str, Any] | None = None):
        self.config, self.build, self.defaults = config, build, dict(defaults or {})

    def __repr__(self) -> str:
        return f"ModelEntry({self.config.__name__}, {self._build!r}, {self.defaults})"


MODELS: dict[str, ModelEntry] = {
    "astg": ModelEntry(ASTGConfig, Lazy("astg_rl.models.astg:make_astg")),
    "astg_spatial": ModelEntry(ASTGConfig, Lazy("astg_rl.models.astg:make_astg"), {"branches": ("spatial",)}),
    "astg_temporal": ModelEntry(ASTGConfig, Lazy("astg_rl.models.astg:make_astg"), {"branches": ("temporal",)}),
    "sarl": ModelEntry(SARLConfig, Lazy("astg_rl.models.sarl:make_sarl")),
    "rgl": ModelEntry(RGLConfig, Lazy("astg_rl.models.rgl:make_rgl")),
    "sgdqn": ModelEntry(SGDQNConfig, Lazy("astg_rl.models.sgdqn:make_sgdqn")),
    "cadrl": ModelEntry(CADRLConfig, Lazy("astg_rl.models.cadrl:make_cadrl")),  # CrowdNav's other value networks (issue #22)
    "lstm_rl": ModelEntry(LSTMRLConfig, Lazy("astg_rl.models.lstm_rl:make_lstm_rl")),
    "om_sarl": ModelEntry(OMSARLConfig, Lazy("astg_rl.models.sarl:make_om_sarl")),
}
for _entry in MODELS.values():  # each model's config dataclass: its section's schema in Hydra's ConfigStore
    register_schema(_entry.config)


def register_model(name: str, config: type, build: Callable[..., Any], **defaults) -> None:
    """Adds (or replaces) a model: ``model.name=<name>`` then builds ``build(config)``; its config dataclass
    is stored in Hydra's ConfigStore as the schema its section is typed with."""
    MODELS[name] = ModelEntry(register_schema(config), build, defaults)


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


def load_model_config(name_or_path: str) -> dict[str, Any]:
    """A model config mapping from ``configs/model/<name>.yaml`` or a YAML path."""
    return load_group_yaml("model", name_or_path)
