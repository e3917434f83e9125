"""The robot-centric features (SPEC §1.6) as the first module of every value network."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from astg_rl.envs.frames import goal_frame, robot_centric_humans, robot_centric_robot, robot_heading, rotate
from astg_rl.tdutils import require

ROBOT_FEATURES = ("features", "robot")  # [..., 5]  d_g, vx', vy', v_pref, r (+ θ' for a unicycle: [..., 6])
HUMAN_FEATURES = ("features", "humans")  # [..., N, 7]  px', py', vx', vy', r_i, d_i, r_i + r
HISTORY_FEATURES = ("features", "history")  # [..., N, H, 7]  the window, in the current robot frame
MASK = ("humans", "mask")  # [..., N]

# Feature widths, named once (the models' first layers are sized by them).
ROBOT_DIM = 5  # s^r: d_g, vx', vy', v_pref, r
HUMAN_DIM = 7  # s^i: px', py', vx', vy', r_i, d_i, r_i + r
HUMAN_STATE_DIM = 5  # the first five of s^i: px', py', vx', vy', r_i (SG-DQN's human input)
SELF_STATE_DIM = 6  # CrowdNav's self state: d_g, v_pref, θ', r, vx', vy' (SARL, RGL)
JOINT_STATE_DIM = SELF_STATE_DIM + HUMAN_DIM  # 13: SARL's per-human joint state
FULL_ROBOT_DIM = 9  # the robot state in the goal frame (SG-DQN's robot input)


class RobotCentricFeatures(TensorDictModuleBase):
    """Reads ("robot", "state") [..., 9], ("humans", "state") [..., N, 5] and, with
    ``history=True``, ("humans", "history") [..., N, H, 5]; writes the robot-centric features
    above. With ``heading=True`` (a unicycle robot) s^r gains the heading θ' in the goal frame as a
    sixth entry, [..., 6]. Works over any leading dims (``()``, ``[B]``, ``[B, K]``)."""

    def __init__(self, history: bool = True, heading: bool = False):
        super().__init__()
        self.history, self.heading = history, heading
        self.in_keys = [("robot", "state"), ("humans", "state")] + ([("humans", "history")] if history else [])
        self.out_keys = [ROBOT_FEATURES, HUMAN_FEATURES] + ([HISTORY_FEATURES] if history else [])

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        robot = require(td, ("robot", "state"), "RobotCentricFeatures")
        own = robot_centric_robot(robot)
        td.set(ROBOT_FEATURES, torch.cat([own, robot_heading(robot)], dim=-1) if self.heading else own)
        td.set(HUMAN_FEATURES, robot_centric_humans(robot, require(td, ("humans", "state"), "RobotCentricFeatures")))
        if self.history:
            history = require(td, ("humans", "history"), "RobotCentricFeatures")
            td.set(HISTORY_FEATURES, robot_centric_humans(robot, history))
        return td


def sarl_self_state(robot_features: torch.Tensor) -> torch.Tensor:
    """CrowdNav's 6-d self state [d_g, v_pref, θ', r, vx', vy'] from s^r [..., 5] or [..., 6].

    θ' is s^r's sixth entry when it has one (a unicycle robot), else 0: a holonomic robot's heading
    carries no information (CrowdNav does the same).
    """
    d_g, vx, vy, v_pref, r = robot_features[..., :ROBOT_DIM].unbind(-1)
    theta = robot_features[..., ROBOT_DIM] if robot_features.shape[-1] > ROBOT_DIM else torch.zeros_like(d_g)
    return torch.stack([d_g, v_pref, theta, r, vx, vy], dim=-1)


def full_robot_state(robot_state: torch.Tensor, heading: bool = False) -> torch.Tensor:
    """The 9-d robot state in the goal frame (SG-DQN's input): [0, 0, vx', vy', r, d_g, 0, v_pref, θ'],
    θ' the heading in the goal frame with ``heading`` (a unicycle robot), else 0."""
    cos, sin = goal_frame(robot_state)
    vel = rotate(robot_state[..., 2:4], cos, sin)
    d_g = (robot_state[..., 5:7] - robot_state[..., 0:2]).norm(dim=-1, keepdim=True)
    zero = torch.zeros_like(d_g)
    theta = robot_heading(robot_state) if heading else zero
    return torch.cat([zero, zero, vel, robot_state[..., 4:5], d_g, zero, robot_state[..., 7:8], theta], dim=-1)
