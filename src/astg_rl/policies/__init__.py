"""Robot policies: the untrained baselines (ORCA robot, straight-to-goal) and the one-step-lookahead
actor that turns a value network into a policy."""

from astg_rl.policies.baselines import BASELINES, ORCARobot, StraightToGoal, make_baseline
from astg_rl.policies.lookahead import PLANNERS, SCORES, LookaheadActor

__all__ = ["BASELINES", "LookaheadActor", "ORCARobot", "PLANNERS", "SCORES", "StraightToGoal", "make_baseline"]
