"""RGL, value-based (Chen et al. 2020, SPEC §3): a robot node and human nodes, a learned relation
matrix A = row-softmax(X W_a Xᵀ), two graph convolutions with skips, a value head on the robot node.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from torch import nn

from astg_rl.envs.config import ConfigError
from astg_rl.models.astg import ValueHead
from astg_rl.models.common import check_positive_int, check_sizes, mlp
from astg_rl.models.features import HUMAN_FEATURES, MASK, ROBOT_FEATURES, RobotCentricFeatures, sarl_self_state
from astg_rl.models.layers import GraphConv, RelationMatrix

ROBOT_NODE = ("embeddings", "robot_node")  # [..., D]  the robot's node after the graph layers


def crowd_graph_nodes(robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor):
    """Node features [..., 1 + N, D] (robot first) and the node mask [..., 1 + N]."""
    nodes = torch.cat([robot.unsqueeze(-2), humans], dim=-2)
    node_mask = torch.cat([torch.ones((*mask.shape[:-1], 1), dtype=torch.bool), mask], dim=-1)
    return nodes, node_mask


class RelationalGraph(TensorDictModuleBase):
    """Robot 6→64→32 and human 7→64→32 embeddings; H_{l+1} = ReLU(A H_l W_l) + H_l, A from X.

    Writes ("embeddings", "robot_node") [..., 32] and ("attention", "relation") [..., 1+N, 1+N].
    """

    in_keys = [ROBOT_FEATURES, HUMAN_FEATURES, MASK]
    out_keys = [ROBOT_NODE, ("attention", "relation")]

    def __init__(self, robot_mlp=(64, 32), human_mlp=(64, 32), layers: int = 2):
        super().__init__()
        dim = robot_mlp[-1]
        self.robot = mlp(6, robot_mlp, last_activation=True)
        self.human = mlp(7, human_mlp, last_activation=True)
        self.relation = RelationMatrix(dim)
        self.convs = nn.ModuleList([GraphConv(dim, dim) for _ in range(layers)])

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        x, node_mask = crowd_graph_nodes(self.robot(sarl_self_state(td.get(ROBOT_FEATURES))),
                                         self.human(td.get(HUMAN_FEATURES)), td.get(MASK))
        relation = self.relation(x, node_mask.unsqueeze(-1) & node_mask.unsqueeze(-2))
        h = x
        for conv in self.convs:
            h = conv(h, relation) + h
        td.set(ROBOT_NODE, h[..., 0, :])
        td.set(("attention", "relation"), relation)
        return td


@dataclass
class RGLConfig:
    """RGL sizes of SPEC §3."""

    robot_mlp: tuple[int, ...] = (64, 32)  # robot embedding 6 -> 32
    human_mlp: tuple[int, ...] = (64, 32)  # human embedding 7 -> 32
    layers: int = 2  # graph convolutions (shared relation matrix)
    value_mlp: tuple[int, ...] = (150, 100, 100)  # value head on the robot node

    def validate(self) -> None:
        for key in ("robot_mlp", "human_mlp", "value_mlp"):
            check_sizes(f"model.{key}", getattr(self, key))
        check_positive_int("model.layers", self.layers)
        if self.robot_mlp[-1] != self.human_mlp[-1]:
            raise ConfigError("model.human_mlp: its output size must equal robot_mlp's")


def make_rgl(cfg: RGLConfig | None = None) -> TensorDictSequential:
    cfg = cfg or RGLConfig()
    cfg.validate()
    return TensorDictSequential(
        RobotCentricFeatures(history=False),
        RelationalGraph(cfg.robot_mlp, cfg.human_mlp, cfg.layers),
        ValueHead([ROBOT_NODE], cfg.robot_mlp[-1], cfg.value_mlp),
    )
