"""ASTG written the plain way: eager PyTorch on tensors, no tensordict, concatenated first layers and
``nn.GRU``. It shares the weights of a composed ASTG (:func:`plain_astg_value`), so it is the
reference both for correctness (the composed model's tricks must give the same values) and for speed
(``astg-bench-models --plain`` times the composed model against it).
"""

from __future__ import annotations

import torch
from tensordict.nn import TensorDictSequential

from astg_rl.envs.frames import robot_centric_humans, robot_centric_robot
from astg_rl.models.common import human_adjacency, masked_mean, masked_softmax


def plain_astg_value(model: TensorDictSequential, robot_state: torch.Tensor, human_state: torch.Tensor,
                     history: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """V(s) [..., 1] of a full ASTG ``model`` (both branches; a holonomic robot's, without the heading
    input) from the raw observation: robot_state [..., 9], human_state [..., N, 5], history [..., N, H, 5],
    mask [..., N]."""
    features, spatial, temporal, social, head = model
    if features.heading:
        raise ValueError("plain_astg_value: the plain reference has no heading input (a unicycle robot's model)")
    robot = robot_centric_robot(robot_state)
    humans = robot_centric_humans(robot_state, human_state)
    window = robot_centric_humans(robot_state, history)
    adj = human_adjacency(mask)
    e = spatial.embed(torch.cat([robot.unsqueeze(-2).expand(*humans.shape[:-1], -1), humans], dim=-1))
    h_s = e + spatial.layer(e, adj)[0]
    g = temporal.embed(window)
    flat = g.reshape(-1, g.shape[-2], g.shape[-1])
    h = temporal.gru(flat)[1][-1].reshape(*g.shape[:-2], -1)
    h_t = h + temporal.layer(h, adj)[0]
    st = torch.cat([h_s, h_t], dim=-1)
    mean = masked_mean(st, mask).unsqueeze(-2).expand_as(st)
    weights = masked_softmax(social.score(torch.cat([st, mean], dim=-1)).squeeze(-1), mask)
    crowd = (weights.unsqueeze(-1) * st).sum(-2)
    return head.net(torch.cat([robot, crowd], dim=-1))
