"""ASTG (paper §IV, SPEC §3): spatial graph, temporal graph, social attention, value head.

Each branch is its own TensorDictModule; ASTG and its ablations are compositions of them::

    astg          = TensorDictSequential(RobotCentricFeatures(), SpatialGraph(), TemporalGraph(),
                                         SocialAttention([SPATIAL, TEMPORAL]), ValueHead(...))
    astg_spatial  = ... without TemporalGraph, SocialAttention([SPATIAL])
    astg_temporal = ... without SpatialGraph,  SocialAttention([TEMPORAL])

Swap a graph layer in one line: ``SpatialGraph(layer=make_graph_layer("gatv2", 64, 64))``.
"""

from __future__ import annotations

from typing import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from torch import nn

from astg_rl.models.blocks import CROWD, SocialAttention, ValueHead
from astg_rl.models.common import human_adjacency, mlp
from astg_rl.models.features import (
    HISTORY_FEATURES, HUMAN_DIM, HUMAN_FEATURES, MASK, ROBOT_DIM, ROBOT_FEATURES, RobotCentricFeatures,
)
from astg_rl.models.configs import BRANCHES, ASTGConfig  # noqa: F401  (BRANCHES re-exported)
from astg_rl.models.layers import GraphLayer, make_graph_layer

SPATIAL = ("embeddings", "spatial")  # [..., N, 64]  H_S
TEMPORAL = ("embeddings", "temporal")  # [..., N, 32]  H_T


class SpatialGraph(TensorDictModuleBase):
    """e^i = MLP_S(s^r ⊕ s^i); (ẽ, α) = graph layer over the humans; H_S = E + Ẽ.

    Reads ("features", "robot") [..., 5] (or [..., 6] with the heading), ("features", "humans") [..., N, 7], ("humans", "mask");
    writes ("embeddings", "spatial") [..., N, D] and ("attention", "spatial") [..., N, N].
    """

    in_keys = [ROBOT_FEATURES, HUMAN_FEATURES, MASK]
    out_keys = [SPATIAL, ("attention", "spatial")]

    def __init__(self, mlp_sizes: Sequence[int] = (128, 64), layer: GraphLayer | None = None,
                 robot_dim: int = ROBOT_DIM, human_dim: int = HUMAN_DIM):
        super().__init__()
        self.embed = mlp(robot_dim + human_dim, mlp_sizes, last_activation=True)
        dim = mlp_sizes[-1]
        self.layer = layer if layer is not None else make_graph_layer("gat", dim, dim)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        humans, mask, robot = td.get(HUMAN_FEATURES), td.get(MASK), td.get(ROBOT_FEATURES)
        # MLP_S(s^r ⊕ s^i) with its first layer split: the robot's half once per state, not per human
        first, robot_dim = self.embed[0], robot.shape[-1]
        hidden = (nn.functional.linear(humans, first.weight[:, robot_dim:])
                  + nn.functional.linear(robot, first.weight[:, :robot_dim], first.bias).unsqueeze(-2))
        e = self.embed[1:](hidden)
        e_tilde, weights = self.layer(e, human_adjacency(mask))
        td.set(SPATIAL, e + e_tilde)
        td.set(("attention", "spatial"), weights)
        return td


class TemporalGraph(TensorDictModuleBase):
    """g^i_t = MLP_T(s^i_t) per frame; h^i = GRU over the window; graph layer on H; H_T = H + H̃.

    Reads ("features", "history") [..., N, H, 7] and the mask; writes ("embeddings", "temporal")
    [..., N, D] and ("attention", "temporal") [..., N, N].
    """

    in_keys = [HISTORY_FEATURES, MASK]
    out_keys = [TEMPORAL, ("attention", "temporal")]

    def __init__(self, mlp_sizes: Sequence[int] = (64, 32), gru_hidden: int = 32, layer: GraphLayer | None = None,
                 human_dim: int = HUMAN_DIM):
        super().__init__()
        self.embed = mlp(human_dim, mlp_sizes, last_activation=True)
        self.gru = nn.GRU(mlp_sizes[-1], gru_hidden, batch_first=True)
        self.layer = layer if layer is not None else make_graph_layer("gat", gru_hidden, gru_hidden)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        window, mask = td.get(HISTORY_FEATURES), td.get(MASK)
        g = self.embed(window)  # [..., N, H, D]
        lead, frames = g.shape[:-2], g.shape[-2]
        flat = g.reshape(-1, frames, g.shape[-1])
        if flat.shape[0] > 0:
            last = self.gru(flat)[1][-1] if torch.is_grad_enabled() else gru_last_hidden(self.gru, flat)
            h = last.reshape(*lead, -1)
        else:  # no humans at all
            h = g.new_zeros(*lead, self.gru.hidden_size)
        h_tilde, weights = self.layer(h, human_adjacency(mask))
        td.set(TEMPORAL, h + h_tilde)
        td.set(("attention", "temporal"), weights)
        return td


def gru_last_hidden(gru: nn.GRU, x: torch.Tensor) -> torch.Tensor:
    """The last hidden state of a one-layer ``nn.GRU`` on x [M, T, D], unrolled by hand (no grad).

    The same function as ``gru(x)[1][-1]`` (to float rounding), with its weights, about 2× faster than
    the fused kernel for the large no-grad batches of the lookahead (26k sequences at 5 humans): the
    input products of all steps in two matmuls (r/z with both biases folded, n), time-major so every
    step's slice is contiguous, gates updated in place, and no recurrent matmul at the first step
    (h = 0). Slower with autograd, so TemporalGraph uses it only without grad.
    """
    size = gru.hidden_size
    w_ih, w_hh, b_ih, b_hh = gru.weight_ih_l0, gru.weight_hh_l0, gru.bias_ih_l0, gru.bias_hh_l0
    steps = x.transpose(0, 1)  # [T, M, D]
    gates_rz = nn.functional.linear(steps, w_ih[:2 * size], b_ih[:2 * size] + b_hh[:2 * size])  # [T, M, 2H]
    gates_n = nn.functional.linear(steps, w_ih[2 * size:], b_ih[2 * size:])  # [T, M, H]
    w_rz, w_n, b_n = w_hh[:2 * size], w_hh[2 * size:], b_hh[2 * size:]
    if torch.compiler.is_exporting():  # the same steps out of place: an in-place step on a slice is exported
        return _gru_last_hidden_out_of_place(gates_rz, gates_n, w_rz, w_n, b_n, size)  # as a copy of the whole
    h = None
    for t in range(x.shape[1]):
        if h is None:  # h = 0: the recurrent products are the biases alone
            rz = gates_rz[t].sigmoid_()
            n = gates_n[t].add_(rz[:, :size] * b_n).tanh_()
            h = n - rz[:, size:] * n
        else:
            rz = gates_rz[t].add_(nn.functional.linear(h, w_rz)).sigmoid_()
            n = gates_n[t].add_(rz[:, :size] * nn.functional.linear(h, w_n, b_n)).tanh_()
            h = n + rz[:, size:] * (h - n)
    return h


def _gru_last_hidden_out_of_place(gates_rz: torch.Tensor, gates_n: torch.Tensor, w_rz: torch.Tensor,
                                  w_n: torch.Tensor, b_n: torch.Tensor, size: int) -> torch.Tensor:
    """:func:`gru_last_hidden`'s steps without writes into the gate tensors (for ``torch.export``: ONNX
    has no views, and each write became a ScatterElements copy of the whole [T, M, 2H], 57% of an
    exported ASTG decision). The same operations in the same order: the same bits."""
    h = None
    for t in range(gates_rz.shape[0]):
        if h is None:
            rz = gates_rz[t].sigmoid()
            n = (gates_n[t] + rz[:, :size] * b_n).tanh()
            h = n - rz[:, size:] * n
        else:
            rz = (gates_rz[t] + nn.functional.linear(h, w_rz)).sigmoid()
            n = (gates_n[t] + rz[:, :size] * nn.functional.linear(h, w_n, b_n)).tanh()
            h = n + rz[:, size:] * (h - n)
    return h


# ---------------------------------------------------------------------- config and factory


def make_astg(cfg: ASTGConfig | None = None, heading: bool = False) -> TensorDictSequential:
    """ASTG (both branches) or an ablation (``branches=("spatial",)`` / ``("temporal",)``); with
    ``heading`` (a unicycle robot) s^r carries the robot's heading (6 entries)."""
    cfg = cfg or ASTGConfig()
    cfg.validate()
    robot_dim = ROBOT_DIM + int(heading)
    modules: list[TensorDictModuleBase] = [RobotCentricFeatures(history="temporal" in cfg.branches, heading=heading)]
    keys, dim = [], 0
    if "spatial" in cfg.branches:
        d = cfg.spatial_mlp[-1]
        modules.append(SpatialGraph(cfg.spatial_mlp, make_graph_layer(cfg.spatial_layer, d, d, **cfg.layer_kwargs),
                                    robot_dim=robot_dim))
        keys.append(SPATIAL)
        dim += d
    if "temporal" in cfg.branches:
        d = cfg.gru_hidden
        layer = make_graph_layer(cfg.temporal_layer, d, d, **cfg.layer_kwargs)
        modules.append(TemporalGraph(cfg.temporal_mlp, cfg.gru_hidden, layer))
        keys.append(TEMPORAL)
        dim += d
    modules.append(SocialAttention(keys, dim, cfg.attention_mlp))
    modules.append(ValueHead([ROBOT_FEATURES, CROWD], robot_dim + dim, cfg.value_mlp))
    return TensorDictSequential(*modules)
