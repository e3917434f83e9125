"""Robot policies that need no training (the ORCA robot, straight-to-goal)."""

from astg_rl.policies.baselines import BASELINES, ORCARobot, StraightToGoal, make_baseline, nearest_action

__all__ = ["BASELINES", "ORCARobot", "StraightToGoal", "make_baseline", "nearest_action"]
