"""Robot policies: the untrained baselines (ORCA robot, straight-to-goal), the one-step-lookahead
actor that turns a value network into a policy, and :func:`load_policy`, the one way from a
checkpoint to that actor."""

from astg_rl.policies.baselines import BASELINES, ORCARobot, StraightToGoal, make_baseline
from astg_rl.policies.lookahead import PLANNERS, SCORES, LookaheadActor, PlannerConfig
from astg_rl.policies.trained import TrainedPolicy, load_policy

__all__ = ["BASELINES", "LookaheadActor", "ORCARobot", "PLANNERS", "PlannerConfig", "SCORES", "StraightToGoal",
           "TrainedPolicy", "load_policy", "make_baseline"]
