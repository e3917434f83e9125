"""CADRL (Chen et al. 2017, as CrowdNav implements it): the value of the joint state of the robot and
one human, and, with several humans, the value of the most dangerous one (the smallest).

Composition: RobotCentricFeatures(history=False) → PairValues (an MLP on each human's 13-d joint state
[self 6, human 7]) → the masked minimum over the humans.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase, TensorDictSequential

from astg_rl.models.blocks import STATE_VALUE
from astg_rl.models.common import mlp
from astg_rl.models.configs import CADRLConfig
from astg_rl.models.features import (
    HUMAN_FEATURES, JOINT_STATE_DIM, MASK, ROBOT_FEATURE, ROBOT_FEATURES, SELF_STATE_DIM, RobotCentricFeatures,
    sarl_self_state,
)

PAIR_VALUES = ("embeddings", "pair_values")  # [..., N]  V(self, human i); +inf where masked
FREE_ROAD_M = 10.0  # with no human at all, the pair value of a still human this far ahead stands in


class PairValues(TensorDictModuleBase):
    """V(s) = min_i MLP([self state, s^i]) over the real humans ([..., 1]); with no human, the MLP of
    the self state beside a still human of the robot's size 10 m ahead (a free road). Also writes each
    human's value."""

    in_keys = [ROBOT_FEATURES, HUMAN_FEATURES, MASK]
    out_keys = [PAIR_VALUES, STATE_VALUE]

    def __init__(self, sizes=(150, 100, 100)):
        super().__init__()
        self.net = mlp(JOINT_STATE_DIM, [*sizes, 1])

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        own = sarl_self_state(td.get(ROBOT_FEATURES))
        humans, mask = td.get(HUMAN_FEATURES), td.get(MASK)
        r = td.get(ROBOT_FEATURES)[..., ROBOT_FEATURE.radius].unsqueeze(-2)  # [..., 1, 1] the robot's radius
        far = torch.tensor([FREE_ROAD_M, 0.0, 0.0, 0.0, 0.0, FREE_ROAD_M, 0.0], dtype=humans.dtype, device=humans.device)
        alone = far + torch.cat([torch.zeros_like(r).expand(*r.shape[:-1], 4), r, torch.zeros_like(r), 2 * r], dim=-1)
        humans = torch.cat([humans, alone], dim=-2)  # the free-road entry, used only without real humans
        joint = torch.cat([own.unsqueeze(-2).expand(*humans.shape[:-1], SELF_STATE_DIM), humans], dim=-1)
        values = self.net(joint).squeeze(-1)  # [..., N + 1]
        none = ~mask.any(-1, keepdim=True)
        values = values.masked_fill(~torch.cat([mask, none], dim=-1), float("inf"))
        td.set(PAIR_VALUES, values[..., :-1])
        td.set(STATE_VALUE, values.min(-1, keepdim=True).values)
        return td


def make_cadrl(cfg: CADRLConfig | None = None, heading: bool = False) -> TensorDictSequential:
    cfg = cfg or CADRLConfig()
    return TensorDictSequential(RobotCentricFeatures(history=False, heading=heading), PairValues(cfg.value_mlp))
