"""Graph layer registry: one message-passing step over a node set with an adjacency mask.

Every layer maps ``x`` [..., N, D_in] and ``adj`` [..., N, N] (bool; row i receives from column j)
to ``(out [..., N, D_out], weights [..., N, N])``, where ``weights`` are the normalised edge
weights (attention or relation), for plots. Residual connections are the caller's business.

Add a layer: a subclass of :class:`GraphLayer` and an entry in :data:`GRAPH_LAYERS` (or
:func:`register_graph_layer`); ASTG, SG-DQN and the config factory then accept its name.
"""

from __future__ import annotations

from typing import Callable, Sequence

import torch
from torch import nn
from torch.nn import functional as F

from astg_rl.config import ConfigError
from astg_rl.models.common import masked_softmax, mlp
from astg_rl.models.layer_registry import GRAPH_LAYERS, check_graph_layer, register_graph_layer  # noqa: F401


class GraphLayer(nn.Module):
    """Base class; ``in_dim`` and ``out_dim`` are the node feature sizes."""

    def __init__(self, in_dim: int, out_dim: int):
        super().__init__()
        self.in_dim, self.out_dim = in_dim, out_dim

    def forward(self, x: torch.Tensor, adj: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        raise NotImplementedError


class GATLayer(GraphLayer):
    """Graph attention (Veličković et al.), single head, as in the ASTG paper:
    α_ij = softmax_j(LeakyReLU(a[W x_i ‖ W x_j])), out_i = σ(Σ_j α_ij W x_j).

    ``attention_hidden`` replaces the linear scorer ``a`` by an MLP with those hidden sizes (SG-DQN
    scores pairs with 64→64→1); ``activation`` is σ ("elu", "relu" or "none"). The scorer's first
    linear map of [W x_i ‖ W x_j] is split into a receiver and a sender part, so no [N, N, 2D]
    tensor of pairs is ever built.
    """

    def __init__(self, in_dim: int, out_dim: int, negative_slope: float = 0.2,
                 attention_hidden: Sequence[int] = (), activation: str = "elu"):
        super().__init__(in_dim, out_dim)
        self.W = nn.Linear(in_dim, out_dim, bias=False)
        first = attention_hidden[0] if attention_hidden else 1
        self.score_receiver = nn.Linear(out_dim, first)
        self.score_sender = nn.Linear(out_dim, first, bias=False)
        self.score_rest = mlp(first, [*attention_hidden[1:], 1]) if attention_hidden else None
        self.negative_slope = negative_slope
        self.activation = _activation(activation)

    def forward(self, x, adj):
        wx = self.W(x)
        scores = self.score_receiver(wx).unsqueeze(-2) + self.score_sender(wx).unsqueeze(-3)  # [..., N, N, H]
        if self.score_rest is not None:
            scores = self.score_rest(F.relu(scores))
        scores = F.leaky_relu(scores.squeeze(-1), self.negative_slope)
        weights = masked_softmax(scores, adj)
        return self.activation(weights @ wx), weights


class GATv2Layer(GraphLayer):
    """GATv2 (Brody et al.): α_ij = softmax_j(a · LeakyReLU(W_l x_i + W_r x_j)), out_i = σ(Σ_j α_ij W_r x_j)."""

    def __init__(self, in_dim: int, out_dim: int, negative_slope: float = 0.2, activation: str = "elu"):
        super().__init__(in_dim, out_dim)
        self.W_left = nn.Linear(in_dim, out_dim)
        self.W_right = nn.Linear(in_dim, out_dim)
        self.a = nn.Linear(out_dim, 1, bias=False)
        self.negative_slope = negative_slope
        self.activation = _activation(activation)

    def forward(self, x, adj):
        left, right = self.W_left(x), self.W_right(x)
        hidden = F.leaky_relu(left.unsqueeze(-2) + right.unsqueeze(-3), self.negative_slope)
        weights = masked_softmax(self.a(hidden).squeeze(-1), adj)
        return self.activation(weights @ right), weights


class RelationMatrix(nn.Module):
    """RGL's learned relation: A = row-softmax(X W_a Xᵀ) over the adjacency mask. [..., N, D] -> [..., N, N]."""

    def __init__(self, dim: int):
        super().__init__()
        self.W_a = nn.Parameter(torch.empty(dim, dim))
        nn.init.orthogonal_(self.W_a)

    def forward(self, x: torch.Tensor, adj: torch.Tensor) -> torch.Tensor:
        return masked_softmax(x @ self.W_a @ x.transpose(-1, -2), adj)


class GraphConv(nn.Module):
    """One graph convolution with a given relation: ReLU(A X W). [..., N, D_in] -> [..., N, D_out]."""

    def __init__(self, in_dim: int, out_dim: int):
        super().__init__()
        self.W = nn.Linear(in_dim, out_dim, bias=False)

    def forward(self, x: torch.Tensor, relation: torch.Tensor) -> torch.Tensor:
        return F.relu(relation @ self.W(x))


class RelationGCNLayer(GraphLayer):
    """A GCN step with RGL's learned relation matrix computed from this layer's input."""

    def __init__(self, in_dim: int, out_dim: int):
        super().__init__(in_dim, out_dim)
        self.relation = RelationMatrix(in_dim)
        self.conv = GraphConv(in_dim, out_dim)

    def forward(self, x, adj):
        relation = self.relation(x, adj)
        return self.conv(x, relation), relation


class IdentityLayer(GraphLayer):
    """No message passing: out = x (the weights are the self loops)."""

    def __init__(self, in_dim: int, out_dim: int, **_: object):
        if in_dim != out_dim:
            raise ValueError(f"identity graph layer: in_dim {in_dim} != out_dim {out_dim}")
        super().__init__(in_dim, out_dim)

    def forward(self, x, adj):
        eye = torch.eye(x.shape[-2], dtype=torch.bool, device=x.device)
        return x, (adj & eye).to(x.dtype)


def _activation(name: str) -> Callable[[torch.Tensor], torch.Tensor]:
    table = {"elu": F.elu, "relu": F.relu, "none": lambda t: t}
    if name not in table:
        raise ConfigError(f"graph layer activation: unknown {name!r}; known: {sorted(table)}")
    return table[name]


def make_graph_layer(name: str, in_dim: int, out_dim: int, **kwargs) -> GraphLayer:
    """A registered graph layer by name."""
    if name not in GRAPH_LAYERS:
        raise ConfigError(f"graph layer: unknown layer {name!r}; known: {sorted(GRAPH_LAYERS)}")
    try:
        return GRAPH_LAYERS[name](in_dim, out_dim, **kwargs)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"graph layer {name!r}: bad arguments {sorted(kwargs)} ({err})") from None
