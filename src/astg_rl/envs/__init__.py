"""The crowd simulator: config, scenarios, dynamics, ORCA humans and the batched TorchRL env.

Names are imported on first use: the config, the registries and the scenarios without torch, the env
and its dynamics with it.
"""

from astg_rl.lazy import lazy_exports

_EXPORTS = {
    "ConfigError": "config", "EnvConfig": "config", "load_env_config": "config",
    "CrowdNavEnv": "crowd_nav", "make_env_config": "crowd_nav", "OBSERVATION_KEYS": "layout",
    **{name: "dynamics" for name in (
        "EVENT_COLLISION", "EVENT_NAMES", "EVENT_NONE", "EVENT_SUCCESS", "EVENT_TIMEOUT", "action_table",
        "action_velocities", "lookahead", "nearest_action", "step_outcome", "unicycle_actions")},
    **{name: "frames" for name in ("robot_centric", "robot_centric_humans", "robot_centric_robot")},
    "SCENARIOS": "registry", "register_scenario": "registry",
    "PlacementError": "scenarios", "Scenario": "scenarios", "sample_world": "scenarios",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
