"""SARL (Chen et al. 2019, SPEC §3): pairwise MLPs, self-attention pooling, value MLP.

Composition: RobotCentricFeatures(history=False) → SARLEmbedding → SocialAttention (scores on
mlp1 features, pooled mlp2 features) → ValueHead([self state, crowd feature]).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase, TensorDictSequential

from astg_rl.config import check_sizes
from astg_rl.models.blocks import CROWD, SocialAttention, ValueHead
from astg_rl.models.common import mlp
from astg_rl.models.features import (
    HUMAN_FEATURES, JOINT_STATE_DIM, ROBOT_FEATURES, SELF_STATE_DIM, RobotCentricFeatures, sarl_self_state,
)

SELF_STATE = ("features", "self")  # [..., 6]  d_g, v_pref, θ', r, vx', vy'
PAIRWISE = ("embeddings", "pairwise")  # [..., N, 100]  mlp1 of the 13-d joint state
PAIRWISE_VALUE = ("embeddings", "pairwise_value")  # [..., N, 50]  mlp2


class SARLEmbedding(TensorDictModuleBase):
    """Per human, the 13-d joint state [self 6, human 7] through mlp1, then mlp2."""

    in_keys = [ROBOT_FEATURES, HUMAN_FEATURES]
    out_keys = [SELF_STATE, PAIRWISE, PAIRWISE_VALUE]

    def __init__(self, mlp1=(150, 100), mlp2=(100, 50)):
        super().__init__()
        self.mlp1 = mlp(JOINT_STATE_DIM, mlp1, last_activation=True)
        self.mlp2 = mlp(mlp1[-1], mlp2)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        own = sarl_self_state(td.get(ROBOT_FEATURES))
        humans = td.get(HUMAN_FEATURES)
        joint = torch.cat([own.unsqueeze(-2).expand(*humans.shape[:-1], SELF_STATE_DIM), humans], dim=-1)
        pairwise = self.mlp1(joint)
        td.set(SELF_STATE, own)
        td.set(PAIRWISE, pairwise)
        td.set(PAIRWISE_VALUE, self.mlp2(pairwise))
        return td


@dataclass
class SARLConfig:
    """SARL sizes of SPEC §3."""

    mlp1: tuple[int, ...] = (150, 100)  # joint state 13 -> pairwise feature
    mlp2: tuple[int, ...] = (100, 50)  # pairwise feature -> pooled value feature
    attention_mlp: tuple[int, ...] = (100, 100)  # scores on [mlp1_i, mean mlp1]
    value_mlp: tuple[int, ...] = (150, 100, 100)  # mlp3 on [self 6, crowd 50]

    def validate(self) -> None:
        for key in ("mlp1", "mlp2", "attention_mlp", "value_mlp"):
            check_sizes(f"model.{key}", getattr(self, key))


def make_sarl(cfg: SARLConfig | None = None) -> TensorDictSequential:
    cfg = cfg or SARLConfig()
    return TensorDictSequential(
        RobotCentricFeatures(history=False),
        SARLEmbedding(cfg.mlp1, cfg.mlp2),
        SocialAttention([PAIRWISE], cfg.mlp1[-1], cfg.attention_mlp, value_key=PAIRWISE_VALUE),
        ValueHead([SELF_STATE, CROWD], SELF_STATE_DIM + cfg.mlp2[-1], cfg.value_mlp),
    )
