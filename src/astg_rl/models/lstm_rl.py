"""LSTM-RL (CrowdNav's lstm_rl, its value network without the interaction module): an LSTM reads the
humans' joint states ordered by distance, farthest first and closest last; its last hidden state,
beside the self state, goes through the value MLP.

Composition: RobotCentricFeatures(history=False) → HumansByDistance (the LSTM) → ValueHead([self state,
crowd]).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from torch import nn

from astg_rl.models.blocks import CROWD, ValueHead
from astg_rl.models.configs import LSTMRLConfig
from astg_rl.models.features import (
    HUMAN_FEATURES, JOINT_STATE_DIM, MASK, ROBOT_FEATURES, SELF_STATE_DIM, RobotCentricFeatures, sarl_self_state,
)
from astg_rl.models.sarl import SELF_STATE

DISTANCE = 5  # the column of s^i holding the human's distance d_i


class HumansByDistance(TensorDictModuleBase):
    """The LSTM over the humans' 13-d joint states [self 6, s^i 7], sorted by distance with the closest
    last; masked humans are skipped (the hidden state passes them unchanged), so the result is that of
    the real humans alone. Writes the self state [..., 6] and the last hidden state [..., hidden]
    (zeros without humans)."""

    in_keys = [ROBOT_FEATURES, HUMAN_FEATURES, MASK]
    out_keys = [SELF_STATE, CROWD]

    def __init__(self, hidden: int = 50):
        super().__init__()
        self.cell = nn.LSTMCell(JOINT_STATE_DIM, hidden)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        own = sarl_self_state(td.get(ROBOT_FEATURES))
        humans, mask = td.get(HUMAN_FEATURES), td.get(MASK)
        lead, n = humans.shape[:-2], humans.shape[-2]
        # masked humans first (skipped), then the real ones from the farthest to the closest
        key = torch.where(mask, -humans[..., DISTANCE], torch.full_like(humans[..., DISTANCE], -float("inf")))
        order = stable_argsort(key)
        humans = humans.gather(-2, order.unsqueeze(-1).expand_as(humans))
        mask = mask.gather(-1, order)
        joint = torch.cat([own.unsqueeze(-2).expand(*lead, n, SELF_STATE_DIM), humans], dim=-1)
        joint, mask = joint.reshape(own[..., 0].numel(), n, JOINT_STATE_DIM), mask.reshape(own[..., 0].numel(), n, 1)
        h = joint.new_zeros(joint.shape[0], self.cell.hidden_size)
        c = torch.zeros_like(h)
        for i in range(n):
            h_next, c_next = self.cell(joint[:, i], (h, c))
            h, c = torch.where(mask[:, i], h_next, h), torch.where(mask[:, i], c_next, c)
        td.set(SELF_STATE, own)
        td.set(CROWD, h.reshape(*lead, -1))
        return td


def stable_argsort(key: torch.Tensor) -> torch.Tensor:
    """``key.argsort(dim=-1, stable=True)`` [..., N]. Exported (ONNX has no stable sort) as the sort of each
    entry's rank in the stable order, Σ_j [k_j < k_i] + Σ_{j<i} [k_j = k_i]: ranks are distinct, so any
    sort of them is that order."""
    if not torch.compiler.is_exporting():
        return key.argsort(dim=-1, stable=True)
    n = key.shape[-1]
    before = key.unsqueeze(-2) < key.unsqueeze(-1)  # [..., i, j]: k_j < k_i
    earlier = torch.ones(n, n, dtype=torch.bool, device=key.device).tril(-1)  # j < i
    tied = (key.unsqueeze(-2) == key.unsqueeze(-1)) & earlier
    rank = before.sum(-1) + tied.sum(-1)
    return rank.argsort(dim=-1)


def make_lstm_rl(cfg: LSTMRLConfig | None = None, heading: bool = False) -> TensorDictSequential:
    cfg = cfg or LSTMRLConfig()
    return TensorDictSequential(
        RobotCentricFeatures(history=False, heading=heading),
        HumansByDistance(cfg.hidden),
        ValueHead([SELF_STATE, CROWD], SELF_STATE_DIM + cfg.hidden, cfg.value_mlp),
    )
