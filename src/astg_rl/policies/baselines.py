"""Robot baselines that need no training: the ORCA robot and straight-to-goal.

Both are TensorDictModules reading ``("robot", "state")`` (and the humans, for ORCA) and writing a
continuous ``"action"`` [*B, 2]: the velocity they want (vx, vy), or for a unicycle robot the nearest
feasible (v, rotation). Given the env's discrete action table they write the index of the action whose
move is nearest instead, so they also drive a discrete env.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from astg_rl.envs.config import EnvConfig
from astg_rl.envs.dynamics import feasible_unicycle, nearest_action
from astg_rl.envs.orca import ORCARobotPlanner
from astg_rl.envs.state import ROBOT
from astg_rl.policies.registry import BASELINES, check_baseline


class _VelocityPolicy(TensorDictModuleBase):
    """Writes the action that moves the robot nearest to :meth:`velocity`: that velocity (holonomic),
    the nearest feasible (v, rotation) (unicycle), or, given a discrete action table, the index of the
    row whose move is nearest (:func:`~astg_rl.envs.dynamics.nearest_action`)."""

    out_keys = ["action"]

    def __init__(self, cfg: EnvConfig, action_table: torch.Tensor | None = None):
        super().__init__()
        self.action_table = action_table
        self.kinematics = cfg.robot.kinematics
        self.v_max, self.rotation_constraint = cfg.robot.v_pref, cfg.robot.rotation_constraint

    def velocity(self, td: TensorDictBase) -> torch.Tensor:
        raise NotImplementedError

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        velocity, robot = self.velocity(td), td.get(("robot", "state"))
        if self.action_table is not None:
            td.set("action", nearest_action(robot, velocity, self.action_table, self.kinematics))
        elif self.kinematics == "unicycle":
            td.set("action", feasible_unicycle(robot, velocity, self.v_max, self.rotation_constraint))
        else:
            td.set("action", velocity)
        return td


class StraightToGoal(_VelocityPolicy):
    """Heads straight for the goal at v_pref, slowing on the last step so as to stop on it."""

    in_keys = [("robot", "state")]

    def __init__(self, cfg: EnvConfig, action_table: torch.Tensor | None = None):
        super().__init__(cfg, action_table)
        self.time_step = cfg.time_step

    def velocity(self, td: TensorDictBase) -> torch.Tensor:
        robot = td.get(("robot", "state"))
        delta = robot[..., ROBOT.goal] - robot[..., ROBOT.pos]
        dist = delta.norm(dim=-1, keepdim=True)
        speed = torch.minimum(robot[..., ROBOT.v_pref], dist / self.time_step)
        return delta / dist.clamp_min(1e-9) * speed


class ORCARobot(_VelocityPolicy):
    """The ORCA robot of SPEC §1.2/§2 (see :class:`ORCARobotPlanner`); ``safety_space`` in metres."""

    in_keys = [("robot", "state"), ("humans", "state"), ("humans", "static"), ("humans", "mask")]

    def __init__(self, cfg: EnvConfig, safety_space: float = 0.0, action_table: torch.Tensor | None = None):
        super().__init__(cfg, action_table)
        self.planner = ORCARobotPlanner(cfg, safety_space)

    def velocity(self, td: TensorDictBase) -> torch.Tensor:
        if td.batch_dims != 1:
            raise ValueError(f"ORCARobot: expects a tensordict of batch [B], got {list(td.batch_size)}")
        return self.planner.velocity(td.get(("robot", "state")), td.get(("humans", "state")),
                                     td.get(("humans", "static")), td.get(("humans", "mask")))


def orca_baseline(cfg: EnvConfig, action_table: torch.Tensor | None = None, safety_space: float = 0.0) -> ORCARobot:
    """The ORCA robot (``BASELINES["orca"]``)."""
    return ORCARobot(cfg, safety_space, action_table)


def straight_baseline(cfg: EnvConfig, action_table: torch.Tensor | None = None, **_) -> StraightToGoal:
    """Straight to the goal at v_pref (``BASELINES["straight"]``)."""
    return StraightToGoal(cfg, action_table)


def make_baseline(name: str, cfg: EnvConfig, action_table: torch.Tensor | None = None, **kwargs) -> _VelocityPolicy:
    """A baseline policy by name ("orca", "straight") for env config ``cfg``."""
    check_baseline(name)
    return BASELINES[name](cfg, action_table=action_table, **kwargs)
