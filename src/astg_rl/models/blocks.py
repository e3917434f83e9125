"""Building blocks shared by several value networks: social attention pooling, the value head and
the robot-plus-humans node set of the graph models."""

from __future__ import annotations

from typing import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch.nn import functional as F

from astg_rl.models.common import masked_mean, masked_softmax, mlp
from astg_rl.models.features import MASK

CROWD = ("embeddings", "crowd")  # [..., D]  c, the crowd feature pooled by SocialAttention
STATE_VALUE = "state_value"  # [..., 1]  V(s)
ROBOT_NODE = ("embeddings", "robot_node")  # [..., D]  the robot's node after the graph layers (RGL, SG-DQN)


def crowd_graph_nodes(robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor):
    """Node features [..., 1 + N, D] (robot first) from robot [..., D] and humans [..., N, D], and
    the node mask [..., 1 + N] (the robot is always real)."""
    nodes = torch.cat([robot.unsqueeze(-2), humans], dim=-2)
    node_mask = torch.cat([mask.new_ones((*mask.shape[:-1], 1)), mask], dim=-1)
    return nodes, node_mask


class SocialAttention(TensorDictModuleBase):
    """ST^i = concat of the embeddings; ST^m = mean_i ST^i; w^i = f_α(ST^i, ST^m);
    c = Σ_i softmax(w)^i V^i with V = ST (ASTG) or the embedding at ``value_key`` (SARL).

    Writes ``out_key`` [..., D_V] and ("attention", "social") [..., N] (masked humans get 0).
    """

    def __init__(self, embedding_keys: Sequence, embedding_dim: int, mlp_sizes: Sequence[int] = (100, 100),
                 value_key=None, out_key=CROWD):
        super().__init__()
        self.embedding_keys = list(embedding_keys)
        self.value_key = value_key
        self.in_keys = self.embedding_keys + ([value_key] if value_key is not None else []) + [MASK]
        self.out_keys = [out_key, ("attention", "social")]
        self.out_key = out_key
        self.score = mlp(2 * embedding_dim, [*mlp_sizes, 1])

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        mask = td.get(MASK)
        st = torch.cat([td.get(k) for k in self.embedding_keys], dim=-1)
        weights = masked_softmax(self.score_humans(st, masked_mean(st, mask)), mask)
        values = st if self.value_key is None else td.get(self.value_key)
        td.set(self.out_key, (weights.unsqueeze(-1) * values).sum(-2))
        td.set(("attention", "social"), weights)
        return td


    def score_humans(self, st: torch.Tensor, mean: torch.Tensor) -> torch.Tensor:
        """w^i = f_α(ST^i ⊕ ST^m): [..., N]. The first layer is split into its ST^i and ST^m halves, so
        the mean's half is computed once per state, not once per human, and no [..., N, 2D] is built."""
        first, dim = self.score[0], st.shape[-1]
        hidden = F.linear(st, first.weight[:, :dim]) + F.linear(mean, first.weight[:, dim:], first.bias).unsqueeze(-2)
        return self.score[1:](hidden).squeeze(-1)


class ValueHead(TensorDictModuleBase):
    """V = MLP(concat of ``in_keys``) -> ``out_key`` [..., 1]."""

    def __init__(self, in_keys: Sequence, in_dim: int, mlp_sizes: Sequence[int] = (150, 100, 100),
                 out_key=STATE_VALUE):
        super().__init__()
        self.in_keys = list(in_keys)
        self.out_keys = [out_key]
        self.net = mlp(in_dim, [*mlp_sizes, 1])

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        td.set(self.out_keys[0], self.net(torch.cat([td.get(k) for k in self.in_keys], dim=-1)))
        return td
