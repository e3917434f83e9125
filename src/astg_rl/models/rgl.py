"""RGL, value-based (Chen et al. 2020, SPEC §3): a robot node and human nodes, a learned relation
matrix A = row-softmax(X W_a Xᵀ), two graph convolutions with skips, a value head on the robot node.
"""

from __future__ import annotations

from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from torch import nn

from astg_rl.models.blocks import ROBOT_NODE, ValueHead, crowd_graph_nodes
from astg_rl.models.common import mlp
from astg_rl.models.configs import RGLConfig
from astg_rl.models.features import (
    HUMAN_DIM, HUMAN_FEATURES, MASK, ROBOT_FEATURES, SELF_STATE_DIM, RobotCentricFeatures, sarl_self_state,
)
from astg_rl.models.layers import GraphConv, RelationMatrix

class RelationalGraph(TensorDictModuleBase):
    """Robot 6→64→32 and human 7→64→32 embeddings; H_{l+1} = ReLU(A H_l W_l) + H_l, A from X.

    Writes ("embeddings", "robot_node") [..., 32] and ("attention", "relation") [..., 1+N, 1+N].
    """

    in_keys = [ROBOT_FEATURES, HUMAN_FEATURES, MASK]
    out_keys = [ROBOT_NODE, ("attention", "relation")]

    def __init__(self, robot_mlp=(64, 32), human_mlp=(64, 32), layers: int = 2):
        super().__init__()
        dim = robot_mlp[-1]
        self.robot = mlp(SELF_STATE_DIM, robot_mlp, last_activation=True)
        self.human = mlp(HUMAN_DIM, human_mlp, last_activation=True)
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


def make_rgl(cfg: RGLConfig | None = None, heading: bool = False) -> TensorDictSequential:
    cfg = cfg or RGLConfig()
    cfg.validate()
    return TensorDictSequential(
        RobotCentricFeatures(history=False, heading=heading),
        RelationalGraph(cfg.robot_mlp, cfg.human_mlp, cfg.layers),
        ValueHead([ROBOT_NODE], cfg.robot_mlp[-1], cfg.value_mlp),
    )
