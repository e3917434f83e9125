"""Robot policies: the untrained baselines (ORCA robot, straight-to-goal), the one-step-lookahead
actor that turns a value network into a policy, and :func:`load_policy`, the one way from a
checkpoint to that actor. Names are imported on first use (the registries and the planner's config
without torch)."""

from astg_rl.lazy import lazy_exports

_EXPORTS = {
    "BASELINES": "registry", "LookaheadActor": "lookahead", "ORCARobot": "baselines", "PLANNERS": "planner",
    "PlannerConfig": "planner", "SCORES": "lookahead", "StraightToGoal": "baselines", "TrainedPolicy": "trained",
    "load_policy": "trained", "make_baseline": "baselines",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
