"""The robot-centric features (SPEC §1.6) as the first module of every value network."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from astg_rl.envs.frames import goal_frame, robot_centric_humans, robot_centric_robot, robot_heading, rotate
from astg_rl.envs.state import ROBOT, columns
from astg_rl.tdutils import require

ROBOT_FEATURES = ("features", "robot")  # [..., 5]  d_g, vx', vy', v_pref, r (+ θ' for a unicycle: [..., 6])
HUMAN_FEATURES = ("features", "humans")  # [..., N, 7]  px', py', vx', vy', r_i, d_i, r_i + r
HISTORY_FEATURES = ("features", "history")  # [..., N, H, 7]  the window, in the current robot frame
MASK = ("humans", "mask")  # [..., N]

# The features' columns, named once (the models' first layers are sized by their widths).
ROBOT_FEATURE_FIELDS = ("d_g", "vx", "vy", "v_pref", "radius")  # s^r (+ "theta", θ', for a unicycle robot)
HUMAN_FEATURE_FIELDS = ("px", "py", "vx", "vy", "radius", "dist", "radius_sum")  # s^i: px', py', vx', vy', r_i, d_i, r_i + r


class ROBOT_FEATURE:
    """Columns of s^r, ROBOT_FEATURES [..., 5] (a unicycle's [..., 6] adds θ' last)."""

    radius = columns(ROBOT_FEATURE_FIELDS, "radius")  # [..., 1]


class HUMAN_FEATURE:
    """Columns of s^i, HUMAN_FEATURES [..., N, 7] (and HISTORY_FEATURES [..., N, H, 7])."""

    pos = columns(HUMAN_FEATURE_FIELDS, "px", "py")  # [..., 2]
    vel = columns(HUMAN_FEATURE_FIELDS, "vx", "vy")  # [..., 2]
    vx = columns(HUMAN_FEATURE_FIELDS, "vx")  # [..., 1]
    vy = columns(HUMAN_FEATURE_FIELDS, "vy")  # [..., 1]
    dist = columns(HUMAN_FEATURE_FIELDS, "dist")  # [..., 1] d_i, the centre distance to the robot
    state = columns(HUMAN_FEATURE_FIELDS, "px", "radius")  # [..., 5] px', py', vx', vy', r_i (SG-DQN's human input)


ROBOT_DIM = len(ROBOT_FEATURE_FIELDS)  # s^r: d_g, vx', vy', v_pref, r
HUMAN_DIM = len(HUMAN_FEATURE_FIELDS)  # s^i: px', py', vx', vy', r_i, d_i, r_i + r
HUMAN_STATE_DIM = HUMAN_FEATURE.state.stop - HUMAN_FEATURE.state.start  # the first five of s^i (SG-DQN's human input)
SELF_STATE_DIM = 6  # CrowdNav's self state: d_g, v_pref, θ', r, vx', vy' (SARL, RGL)
JOINT_STATE_DIM = SELF_STATE_DIM + HUMAN_DIM  # 13: SARL's per-human joint state
FULL_ROBOT_DIM = ROBOT.width  # the robot state in the goal frame (SG-DQN's robot input)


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
    vel = rotate(robot_state[..., ROBOT.vel], cos, sin)
    d_g = (robot_state[..., ROBOT.goal] - robot_state[..., ROBOT.pos]).norm(dim=-1, keepdim=True)
    zero = torch.zeros_like(d_g)
    theta = robot_heading(robot_state) if heading else zero
    return torch.cat([zero, zero, vel, robot_state[..., ROBOT.radius], d_g, zero, robot_state[..., ROBOT.v_pref], theta], dim=-1)
