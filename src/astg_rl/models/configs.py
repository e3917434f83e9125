"""Every shipped model's config dataclass: its keys, their types and checks, the defaults read from its
YAML under ``configs/model``. Torch-free, so that a config is checked before the networks are imported;
the builders (``make_astg``, ``make_sarl``, ...) live beside their modules and take these.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from astg_rl.config import (
    ConfigError, check_int_at_least, check_positive, check_positive_int, check_sizes, defaults_from_yaml,
)
from astg_rl.models.layer_registry import check_graph_layer

BRANCHES = ("spatial", "temporal")  # ASTG's branches (model.branches)


@dataclass
@defaults_from_yaml("model/astg.yaml")
class ASTGConfig:
    """ASTG and its ablations; default sizes of SPEC §3."""

    branches: tuple[str, ...]
    spatial_mlp: tuple[int, ...]
    spatial_layer: str
    temporal_mlp: tuple[int, ...]
    gru_hidden: int
    temporal_layer: str
    attention_mlp: tuple[int, ...]
    value_mlp: tuple[int, ...]
    layer_kwargs: dict = field(default_factory=dict)  # extra arguments of both graph layers

    def validate(self) -> None:
        check_graph_layer("model.spatial_layer", self.spatial_layer)
        check_graph_layer("model.temporal_layer", self.temporal_layer)
        for key in ("spatial_mlp", "temporal_mlp", "attention_mlp", "value_mlp"):
            check_sizes(f"model.{key}", getattr(self, key))
        check_positive_int("model.gru_hidden", self.gru_hidden)
        if not isinstance(self.layer_kwargs, dict):
            raise ConfigError(f"model.layer_kwargs: must be a mapping, got {self.layer_kwargs!r}")
        if not self.branches or any(b not in BRANCHES for b in self.branches) or len(set(self.branches)) != len(self.branches):
            raise ConfigError(f"model.branches: must be a non-empty subset of {list(BRANCHES)}, got {list(self.branches)}")


@dataclass
@defaults_from_yaml("model/sarl.yaml")
class SARLConfig:
    """SARL sizes of SPEC §3."""

    mlp1: tuple[int, ...]
    mlp2: tuple[int, ...]
    attention_mlp: tuple[int, ...]
    value_mlp: tuple[int, ...]

    def validate(self) -> None:
        for key in ("mlp1", "mlp2", "attention_mlp", "value_mlp"):
            check_sizes(f"model.{key}", getattr(self, key))


@dataclass
@defaults_from_yaml("model/om_sarl.yaml")
class OMSARLConfig(SARLConfig):
    """OM-SARL: SARL's sizes and CrowdNav's occupancy map (sarl.config with_om: cell_num 4, cell_size 1,
    om_channel_size 1)."""

    om_cells: int
    om_cell_size: float
    om_channels: int

    def validate(self) -> None:
        super().validate()
        check_int_at_least("model.om_cells", self.om_cells, 1)
        check_positive("model.om_cell_size", self.om_cell_size)
        if self.om_channels not in (1, 3):
            raise ConfigError(f"model.om_channels: must be 1 or 3, got {self.om_channels!r}")


@dataclass
@defaults_from_yaml("model/rgl.yaml")
class RGLConfig:
    """RGL sizes of SPEC §3."""

    robot_mlp: tuple[int, ...]
    human_mlp: tuple[int, ...]
    layers: int
    value_mlp: tuple[int, ...]

    def validate(self) -> None:
        for key in ("robot_mlp", "human_mlp", "value_mlp"):
            check_sizes(f"model.{key}", getattr(self, key))
        check_positive_int("model.layers", self.layers)
        if self.robot_mlp[-1] != self.human_mlp[-1]:
            raise ConfigError("model.human_mlp: its output size must equal robot_mlp's")


@dataclass
@defaults_from_yaml("model/sgdqn.yaml")
class SGDQNConfig:
    """SG-DQN sizes of SPEC §3."""

    robot_mlp: tuple[int, ...]
    human_mlp: tuple[int, ...]
    layer: str
    trunk_mlp: tuple[int, ...]
    value_mlp: tuple[int, ...]
    advantage_mlp: tuple[int, ...]
    n_actions: int | None

    def validate(self) -> None:
        check_graph_layer("model.layer", self.layer)
        for key in ("robot_mlp", "human_mlp", "trunk_mlp", "value_mlp", "advantage_mlp"):
            check_sizes(f"model.{key}", getattr(self, key))
        if self.n_actions is not None:
            check_positive_int("model.n_actions", self.n_actions)
        if self.robot_mlp[-1] != self.human_mlp[-1]:
            raise ConfigError("model.human_mlp: its output size must equal robot_mlp's")


@dataclass
@defaults_from_yaml("model/cadrl.yaml")
class CADRLConfig:
    """CADRL sizes (CrowdNav's cadrl.config: mlp_dims 150, 100, 100, 1)."""

    value_mlp: tuple[int, ...]

    def validate(self) -> None:
        check_sizes("model.value_mlp", self.value_mlp)


@dataclass
@defaults_from_yaml("model/lstm_rl.yaml")
class LSTMRLConfig:
    """LSTM-RL sizes (CrowdNav's lstm_rl.config: global_state_dim 50, mlp_dims 150, 100, 100, 1)."""

    hidden: int
    value_mlp: tuple[int, ...]

    def validate(self) -> None:
        check_int_at_least("model.hidden", self.hidden, 1)
        check_sizes("model.value_mlp", self.value_mlp)

