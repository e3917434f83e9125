"""SARL (Chen et al. 2019, SPEC §3): pairwise MLPs, self-attention pooling, value MLP; and OM-SARL,
SARL with CrowdNav's local occupancy map of the other humans around each human.

Composition: RobotCentricFeatures(history=False) → [OccupancyMaps →] SARLEmbedding → SocialAttention
(scores on mlp1 features, pooled mlp2 features) → ValueHead([self state, crowd feature]).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from torch import nn

from astg_rl.models.blocks import CROWD, SocialAttention, ValueHead
from astg_rl.models.common import mlp
from astg_rl.models.configs import OMSARLConfig, SARLConfig
from astg_rl.models.features import (
    HUMAN_FEATURE, HUMAN_FEATURES, JOINT_STATE_DIM, MASK, ROBOT_FEATURES, SELF_STATE_DIM, RobotCentricFeatures,
    sarl_self_state,
)

SELF_STATE = ("features", "self")  # [..., 6]  d_g, v_pref, θ', r, vx', vy'
PAIRWISE = ("embeddings", "pairwise")  # [..., N, 100]  mlp1 of the 13-d joint state
PAIRWISE_VALUE = ("embeddings", "pairwise_value")  # [..., N, 50]  mlp2
OCCUPANCY = ("features", "occupancy")  # [..., N, cells² · channels]  OM-SARL's map around each human


class OccupancyMaps(TensorDictModuleBase):
    """CrowdNav's local occupancy map of each human: a ``cells`` × ``cells`` grid of ``cell_size`` m
    centred on the human, its x-axis along the human's velocity, holding per cell whether another real
    human stands there (``channels=1``) or that and their mean velocity in the grid's frame (``3``).
    Built from the robot-centric s^i (a still human's grid follows the robot's frame, where CrowdNav's
    follows the world's x-axis). Reads s^i [..., N, 7] and the mask; writes [..., N, cells² · channels]."""

    in_keys = [HUMAN_FEATURES, MASK]
    out_keys = [OCCUPANCY]

    def __init__(self, cells: int = 4, cell_size: float = 1.0, channels: int = 1):
        super().__init__()
        self.cells, self.cell_size, self.channels = cells, cell_size, channels

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        humans, mask = td.get(HUMAN_FEATURES), td.get(MASK)
        n = humans.shape[-2]
        speed = humans[..., HUMAN_FEATURE.vel].norm(dim=-1, keepdim=True)  # [..., N, 1]: the centre human's heading
        moving = speed > 1e-6  # a still human (±0 velocity) keeps the robot frame's axes
        cos = torch.where(moving, humans[..., HUMAN_FEATURE.vx] / speed.clamp_min(1e-6), torch.ones_like(speed))
        sin = torch.where(moving, humans[..., HUMAN_FEATURE.vy] / speed.clamp_min(1e-6), torch.zeros_like(speed))
        rel = humans[..., None, :, HUMAN_FEATURE.pos] - humans[..., :, None, HUMAN_FEATURE.pos]  # [..., centre N, other N, 2]
        x, y = cos * rel[..., 0] + sin * rel[..., 1], -sin * rel[..., 0] + cos * rel[..., 1]
        ix = torch.floor(x / self.cell_size + self.cells / 2)
        iy = torch.floor(y / self.cell_size + self.cells / 2)
        others = mask.unsqueeze(-2) & mask.unsqueeze(-1) & ~torch.eye(n, dtype=torch.bool, device=mask.device)
        inside = others & (ix >= 0) & (ix < self.cells) & (iy >= 0) & (iy < self.cells)
        cell = (iy * self.cells + ix).clamp(0, self.cells ** 2 - 1).long()
        if self.channels == 1:  # whole-number counts, scattered: exact in any order, and no [..., N, N, cells²]
            count = humans.new_zeros((*cell.shape[:-1], self.cells ** 2)).scatter_add_(-1, cell, inside.to(humans.dtype))
            td.set(OCCUPANCY, (count > 0).to(humans.dtype))  # one-hot of pairs (it grew as N² × cells² in memory)
            return td
        member = nn.functional.one_hot(cell, self.cells ** 2).to(humans.dtype) * inside.unsqueeze(-1)  # [.., N, N, C]
        count = member.sum(-2)  # [..., N, cells²] humans per cell of each centre's grid (the means' own rounding)
        vx = cos * humans[..., None, :, 2] + sin * humans[..., None, :, 3]  # the others' velocity, grid frame
        vy = -sin * humans[..., None, :, 2] + cos * humans[..., None, :, 3]
        mean = [(member * v.unsqueeze(-1)).sum(-2) / count.clamp_min(1.0) for v in (vx, vy)]
        td.set(OCCUPANCY, torch.stack([(count > 0).to(humans.dtype), *mean], dim=-1).flatten(-2))
        return td


class SARLEmbedding(TensorDictModuleBase):
    """Per human, the 13-d joint state [self 6, human 7] (beside its occupancy map, OM-SARL) through
    mlp1, then mlp2."""

    out_keys = [SELF_STATE, PAIRWISE, PAIRWISE_VALUE]

    def __init__(self, mlp1=(150, 100), mlp2=(100, 50), occupancy_dim: int = 0):
        super().__init__()
        self.in_keys = [ROBOT_FEATURES, HUMAN_FEATURES] + ([OCCUPANCY] if occupancy_dim else [])
        self.mlp1 = mlp(JOINT_STATE_DIM + occupancy_dim, mlp1, last_activation=True)
        self.mlp2 = mlp(mlp1[-1], mlp2)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        own = sarl_self_state(td.get(ROBOT_FEATURES))
        humans = td.get(HUMAN_FEATURES)
        parts = [own.unsqueeze(-2).expand(*humans.shape[:-1], SELF_STATE_DIM), humans]
        joint = torch.cat(parts + ([td.get(OCCUPANCY)] if OCCUPANCY in self.in_keys else []), dim=-1)
        pairwise = self.mlp1(joint)
        td.set(SELF_STATE, own)
        td.set(PAIRWISE, pairwise)
        td.set(PAIRWISE_VALUE, self.mlp2(pairwise))
        return td


def make_sarl(cfg: SARLConfig | None = None, heading: bool = False) -> TensorDictSequential:
    cfg = cfg or SARLConfig()
    return TensorDictSequential(
        RobotCentricFeatures(history=False, heading=heading),
        SARLEmbedding(cfg.mlp1, cfg.mlp2),
        *_sarl_pooling_and_value(cfg),
    )


def _sarl_pooling_and_value(cfg: SARLConfig) -> list[TensorDictModuleBase]:
    return [
        SocialAttention([PAIRWISE], cfg.mlp1[-1], cfg.attention_mlp, value_key=PAIRWISE_VALUE),
        ValueHead([SELF_STATE, CROWD], SELF_STATE_DIM + cfg.mlp2[-1], cfg.value_mlp),
    ]


def make_om_sarl(cfg: OMSARLConfig | None = None, heading: bool = False) -> TensorDictSequential:
    cfg = cfg or OMSARLConfig()
    return TensorDictSequential(
        RobotCentricFeatures(history=False, heading=heading),
        OccupancyMaps(cfg.om_cells, cfg.om_cell_size, cfg.om_channels),
        SARLEmbedding(cfg.mlp1, cfg.mlp2, occupancy_dim=cfg.om_cells ** 2 * cfg.om_channels),
        *_sarl_pooling_and_value(cfg),
    )
