"""SG-DQN (Zhou et al. 2022, SPEC §3): robot and human embeddings, two single-head GAT layers
evaluated at the robot node, and a dueling head giving one Q-value per discrete action of the env.

Edges: every node receives from every real node (self loops kept) except that humans do not receive
from the robot. The robot node's output is X + H1 + H2 with H1 = GAT1(X), H2 = GAT2(H1).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase, TensorDictSequential

from astg_rl.envs.config import EnvConfig
from astg_rl.models.blocks import ROBOT_NODE, STATE_VALUE, crowd_graph_nodes
from astg_rl.models.common import mlp
from astg_rl.models.configs import SGDQNConfig
from astg_rl.models.features import (
    FULL_ROBOT_DIM, HUMAN_FEATURE, HUMAN_FEATURES, HUMAN_STATE_DIM, MASK, RobotCentricFeatures, full_robot_state,
)
from astg_rl.models.layers import make_graph_layer

ACTION_VALUE = "action_value"  # [..., A]


def robot_star_adjacency(node_mask: torch.Tensor) -> torch.Tensor:
    """[..., 1+N] -> [..., 1+N, 1+N] (receiver, sender): all real pairs, minus robot → human."""
    adj = node_mask.unsqueeze(-1) & node_mask.unsqueeze(-2)
    adj[..., 1:, 0] = False
    return adj


def default_action_count() -> int:
    """Discrete actions of the default env (1 + n_speeds · n_headings), when no env is given."""
    return EnvConfig().action_count


class SocialGraph(TensorDictModuleBase):
    """Robot 9→64→32 and human 5→64→32 embeddings, two graph layers, output at the robot node."""

    in_keys = [("robot", "state"), HUMAN_FEATURES, MASK]
    out_keys = [ROBOT_NODE, ("attention", "graph1"), ("attention", "graph2")]

    def __init__(self, robot_mlp=(64, 32), human_mlp=(64, 32), layer: str = "gat", layer_kwargs=None,
                 heading: bool = False):
        super().__init__()
        self.heading = heading  # a unicycle robot: its heading in the goal frame is the robot input's θ
        dim = robot_mlp[-1]
        self.robot = mlp(FULL_ROBOT_DIM, robot_mlp, last_activation=True)
        self.human = mlp(HUMAN_STATE_DIM, human_mlp, last_activation=True)
        kwargs = dict(negative_slope=0.04, attention_hidden=(64,)) if layer == "gat" else {}
        kwargs.update(layer_kwargs or {})
        self.layer1 = make_graph_layer(layer, dim, dim, **kwargs)
        self.layer2 = make_graph_layer(layer, dim, dim, **kwargs)

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        humans = td.get(HUMAN_FEATURES)[..., HUMAN_FEATURE.state]  # px', py', vx', vy', r
        x, node_mask = crowd_graph_nodes(self.robot(full_robot_state(td.get(("robot", "state")), self.heading)),
                                         self.human(humans), td.get(MASK))
        adj = robot_star_adjacency(node_mask)
        h1, w1 = self.layer1(x, adj)
        h2, w2 = self.layer2(h1, adj)
        td.set(ROBOT_NODE, (x + h1 + h2)[..., 0, :])
        td.set(("attention", "graph1"), w1)
        td.set(("attention", "graph2"), w2)
        return td


class DuelingHead(TensorDictModuleBase):
    """trunk 32→128→128; value 128→128→1; advantage 128→128→A; Q = V + A − mean_a A (per state)."""

    in_keys = [ROBOT_NODE]
    out_keys = [ACTION_VALUE, STATE_VALUE]

    def __init__(self, in_dim: int = 32, trunk=(128, 128), value=(128,), advantage=(128,), n_actions: int | None = None):
        super().__init__()
        n_actions = default_action_count() if n_actions is None else n_actions
        self.trunk = mlp(in_dim, trunk, last_activation=True)
        self.value = mlp(trunk[-1], [*value, 1])
        self.advantage = mlp(trunk[-1], [*advantage, n_actions])

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        z = self.trunk(td.get(ROBOT_NODE))
        value, advantage = self.value(z), self.advantage(z)
        td.set(ACTION_VALUE, value + advantage - advantage.mean(dim=-1, keepdim=True))
        td.set(STATE_VALUE, value)
        return td


def make_sgdqn(cfg: SGDQNConfig | None = None, heading: bool = False) -> TensorDictSequential:
    cfg = cfg or SGDQNConfig()
    cfg.validate()
    dim = cfg.robot_mlp[-1]
    return TensorDictSequential(
        RobotCentricFeatures(history=False),
        SocialGraph(cfg.robot_mlp, cfg.human_mlp, cfg.layer, heading=heading),
        DuelingHead(dim, cfg.trunk_mlp, cfg.value_mlp, cfg.advantage_mlp, cfg.n_actions),
    )
