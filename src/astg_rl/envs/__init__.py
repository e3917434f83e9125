"""The crowd simulator: config, scenarios, dynamics, ORCA humans and the batched TorchRL env."""

from astg_rl.envs.config import ConfigError, EnvConfig, load_env_config
from astg_rl.envs.crowd_nav import OBSERVATION_KEYS, CrowdNavEnv, make_env_config
from astg_rl.envs.dynamics import (
    EVENT_COLLISION,
    EVENT_NAMES,
    EVENT_NONE,
    EVENT_SUCCESS,
    EVENT_TIMEOUT,
    action_table,
    action_velocities,
    lookahead,
    nearest_action,
    step_outcome,
    unicycle_actions,
)
from astg_rl.envs.frames import robot_centric, robot_centric_humans, robot_centric_robot
from astg_rl.envs.scenarios import SCENARIOS, PlacementError, Scenario, register_scenario, sample_world

__all__ = [
    "ConfigError", "CrowdNavEnv", "OBSERVATION_KEYS", "EnvConfig", "EVENT_COLLISION", "EVENT_NAMES", "EVENT_NONE",
    "EVENT_SUCCESS", "EVENT_TIMEOUT", "PlacementError", "SCENARIOS", "Scenario",
    "action_table", "action_velocities", "load_env_config", "lookahead", "make_env_config", "nearest_action",
    "register_scenario", "robot_centric", "robot_centric_humans", "robot_centric_robot", "sample_world",
    "step_outcome", "unicycle_actions",
]
