"""The robot-centric transform of SPEC §1.6 (paper eq. 1), over any leading dims.

The frame has its origin at the robot and its x-axis pointing to the goal,
``rot = atan2(gy − py, gx − px)``. Past frames of the human window are expressed in the same
(current) robot frame.
"""

from __future__ import annotations

import math

import torch

from astg_rl.envs.state import HUMAN, ROBOT


def goal_angle(robot_state: torch.Tensor) -> torch.Tensor:
    """rot = atan2(gy − py, gx − px), the direction to the goal: [..., 9] -> [..., 1]."""
    # one column each, as strided views of the row: atan2's rounding depends on its inputs' layout
    return torch.atan2(robot_state[..., ROBOT.gy] - robot_state[..., ROBOT.py],
                       robot_state[..., ROBOT.gx] - robot_state[..., ROBOT.px])


def goal_frame(robot_state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """cos(rot), sin(rot) of the goal-aligned frame: [..., 9] -> ([..., 1], [..., 1])."""
    rot = goal_angle(robot_state)
    return torch.cos(rot), torch.sin(rot)


def rotate(xy: torch.Tensor, cos: torch.Tensor, sin: torch.Tensor) -> torch.Tensor:
    """World vectors [..., 2] into the frame rotated by rot (cos, sin broadcast to [..., 1])."""
    x, y = xy[..., 0:1], xy[..., 1:2]
    return torch.cat([x * cos + y * sin, -x * sin + y * cos], dim=-1)


def robot_centric_robot(robot_state: torch.Tensor) -> torch.Tensor:
    """s^r = [d_g, vx', vy', v_pref, r]: [..., 9] -> [..., 5]."""
    cos, sin = goal_frame(robot_state)
    d_goal = (robot_state[..., ROBOT.goal] - robot_state[..., ROBOT.pos]).norm(dim=-1, keepdim=True)
    vel = rotate(robot_state[..., ROBOT.vel], cos, sin)
    return torch.cat([d_goal, vel, robot_state[..., ROBOT.v_pref], robot_state[..., ROBOT.radius]], dim=-1)


def wrap_angle(angle: torch.Tensor) -> torch.Tensor:
    """Angles into [−π, π)."""
    return torch.remainder(angle + math.pi, 2 * math.pi) - math.pi


def robot_heading(robot_state: torch.Tensor) -> torch.Tensor:
    """θ' = θ − rot in [−π, π): the robot's heading in the goal frame (a unicycle's; CrowdNav's θ). [..., 9] -> [..., 1]."""
    return wrap_angle(robot_state[..., ROBOT.theta] - goal_angle(robot_state))


def robot_centric_humans(robot_state: torch.Tensor, human_state: torch.Tensor) -> torch.Tensor:
    """s^i = [px', py', vx', vy', r^i, d^i, r^i + r] for every human.

    robot_state [..., 9]; human_state [..., N, 5] or a window [..., N, H, 5] (every frame in the
    current robot frame). Returns [..., N, 7] or [..., N, H, 7].
    """
    extra = human_state.dim() - robot_state.dim()  # 1 for [N, 5], 2 for [N, H, 5]
    robot = robot_state.reshape(*robot_state.shape[:-1], *([1] * extra), robot_state.shape[-1])
    cos, sin = goal_frame(robot)
    rel = human_state[..., HUMAN.pos] - robot[..., ROBOT.pos]
    pos = rotate(rel, cos, sin)
    vel = rotate(human_state[..., HUMAN.vel], cos, sin)
    radius = human_state[..., HUMAN.radius]
    dist = rel.norm(dim=-1, keepdim=True)
    return torch.cat([pos, vel, radius, dist, radius + robot[..., ROBOT.radius].expand_as(radius)], dim=-1)


def robot_centric(robot_state: torch.Tensor, human_state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(s^r [..., 5], s^i [..., N, 7]) of SPEC §1.6."""
    return robot_centric_robot(robot_state), robot_centric_humans(robot_state, human_state)
