"""Tensor helpers shared by the value networks: MLPs, masked softmax and mean, the human graph."""

from __future__ import annotations

from typing import Sequence

import torch
from torch import nn


def mlp(in_dim: int, sizes: Sequence[int], last_activation: bool = False) -> nn.Sequential:
    """Linear layers ``in_dim -> sizes[0] -> ... -> sizes[-1]`` with ReLU between them (and after
    the last one when ``last_activation``)."""
    layers: list[nn.Module] = []
    dims = [in_dim, *sizes]
    for i, (a, b) in enumerate(zip(dims[:-1], dims[1:])):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 1 or last_activation:
            layers.append(nn.ReLU(inplace=True))  # in place: a Linear's output is needed by nothing else
    return nn.Sequential(*layers)


def masked_softmax(scores: torch.Tensor, mask: torch.Tensor, dim: int = -1) -> torch.Tensor:
    """Softmax of ``scores`` over ``dim`` where ``mask`` is true; zeros where it is false, and a row
    with nothing unmasked gives all zeros (not NaN)."""
    scores = scores.masked_fill(~mask, float("-inf"))
    weights = torch.softmax(scores, dim=dim)
    return torch.nan_to_num(weights, nan=0.0) * mask


def masked_mean(x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean of ``x`` [..., N, D] over the humans where ``mask`` [..., N]; zeros without humans."""
    weights = mask.unsqueeze(-1).to(x.dtype)
    return (x * weights).sum(-2) / weights.sum(-2).clamp_min(1.0)


def human_adjacency(mask: torch.Tensor) -> torch.Tensor:
    """Fully connected graph with self loops among real humans: [..., N] -> [..., N, N] (receiver, sender)."""
    return mask.unsqueeze(-1) & mask.unsqueeze(-2)
