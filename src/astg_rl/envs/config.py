"""Configuration of the crowd simulator (SPEC §1), as dataclasses with validation.

Every number of SPEC §1 is a default here; nothing in the simulator hard-codes them. A config is
built from keyword arguments, a nested dict or a YAML file (``configs/env/*.yaml``); a wrong key or
value raises :class:`~astg_rl.config.ConfigError` with a one-line message that names the key. The
mechanics (typed building, YAML with ``defaults:``, dotted overrides) live in :mod:`astg_rl.config`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

from astg_rl.config import (
    ConfigError,
    as_declared,
    check_int_at_least,
    check_non_negative,
    check_positive,
    defaults_from_yaml,
    is_number,
    load_group_yaml,
    merge,
    register_schema,
    shipped_names,
    typed,
    with_dotted,
)
from astg_rl.envs.registry import REWARDS, SCENARIOS

__all__ = ["AgentConfig", "ConfigError", "EnvConfig", "HUMAN_POLICIES", "HumanConfig", "ORCAConfig", "PlacementConfig", "KINEMATICS",
           "RecordingConfig", "RewardConfig",
           "RobotConfig", "env_config_names", "load_env_config"]


@dataclass
class AgentConfig:
    """Body and speed of one kind of agent."""

    radius: float
    v_pref: float


KINEMATICS = ("holonomic", "unicycle")  # how the robot moves (RobotConfig.kinematics)


@register_schema
@dataclass
@defaults_from_yaml("env/default.yaml", "robot")
class RobotConfig(AgentConfig):
    """The robot: start and goal on the crossing circle's y-axis; holonomic or a unicycle."""

    start: tuple[float, float] | None
    goal: tuple[float, float] | None
    visible: bool
    kinematics: str
    rotation_constraint: float


HUMAN_POLICIES = ("orca", "linear", "replay")  # how the dynamic humans move (HumanConfig.policy)


@register_schema
@dataclass
@defaults_from_yaml("env/default.yaml", "human")
class HumanConfig(AgentConfig):
    """The humans: body, speed and how they move (every human alike)."""

    policy: str
    randomize_attributes: bool
    v_pref_range: tuple[float, float]
    radius_range: tuple[float, float]


@register_schema
@dataclass
@defaults_from_yaml("env/default.yaml", "orca")
class ORCAConfig:
    """RVO2 parameters of the human simulator (SPEC §1.2)."""

    neighbor_dist: float
    max_neighbors: int
    time_horizon: float
    time_horizon_obst: float
    radius_margin: float


@register_schema
@dataclass
@defaults_from_yaml("env/default.yaml", "reward")
class RewardConfig:
    """The reward the env pays: ``kind`` names an entry of :data:`astg_rl.envs.rewards.REWARDS`
    (``crowdnav``, SPEC §1.4, the default; ``sgd3qn``, SG-D3QN's dense reward: success 0.25,
    collision −0.25, discomfort_scale 1.0, progress 0.2 in its paper), which reads these numbers; any
    kind adds ``progress`` × the distance to the goal gained in the step (0 in the SPEC).
    """

    kind: str
    success: float
    collision: float
    discomfort_scale: float
    timeout: float
    progress: float

    def validate(self, prefix: str = "env.reward") -> None:
        if self.kind not in REWARDS:
            raise ConfigError(f"{prefix}.kind: unknown reward {self.kind!r}; known: {sorted(REWARDS)}")
        for key in ("success", "collision", "discomfort_scale", "timeout"):
            if not is_number(getattr(self, key)):
                raise ConfigError(f"{prefix}.{key}: must be a number, got {getattr(self, key)!r}")
        check_non_negative(f"{prefix}.progress", self.progress)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], prefix: str) -> "RewardConfig":
        """A validated reward from a mapping (keys not given take the crowdnav defaults)."""
        reward = typed(cls, data, prefix=prefix)
        reward.validate(prefix)
        return reward


@register_schema
@dataclass
@defaults_from_yaml("env/default.yaml", "recording")
class RecordingConfig:
    """Recorded pedestrians (the ETH/UCY scenarios, :mod:`astg_rl.envs.replay`): where the files are,
    their clock, and the seeded rule that places the robot's path across a scene."""

    data: str | None
    seconds_per_frame: float
    robot_distance: float
    path_jitter: float
    path_angle: float
    held_out: str | None
    max_people: int | None


@register_schema
@dataclass
@defaults_from_yaml("env/default.yaml", "placement")
class PlacementConfig:
    """Sampling of starts, goals and static formations (SPEC §1.2-1.3)."""

    start_noise: float
    clearance: float
    static_disk_radius: float
    group_disk_radius: float
    jitter: float
    row_spacing: float
    row_gap: float
    concave_radius: float
    square_width: float
    max_tries: int
    max_world_tries: int


@register_schema
@dataclass
@defaults_from_yaml("env/default.yaml", "density")
class DensityConfig:
    """The crowd sizes of scenario ``density_mix``: each world draws its dynamic and static humans
    uniformly from these inclusive ranges; the env holds the ranges' maxima as slots and masks the rest."""

    dynamic: tuple[int, int]
    static: tuple[int, int]


@register_schema
@dataclass
@defaults_from_yaml("env/default.yaml")
class EnvConfig:
    """Everything that defines a crowd world and its dynamics.

    ``scenario`` names an entry of :data:`astg_rl.envs.scenarios.SCENARIOS`; ``n_dynamic`` and
    ``n_static`` override that scenario's human counts (``None`` keeps the scenario's own).
    """

    scenario: str
    n_dynamic: int | None
    n_static: int | None
    time_step: float
    time_limit: float
    circle_radius: float
    discomfort_dist: float
    history: int
    action_mode: str
    n_speeds: int
    n_headings: int
    seed: int
    robot: RobotConfig = field(default_factory=RobotConfig)
    human: HumanConfig = field(default_factory=HumanConfig)
    orca: ORCAConfig = field(default_factory=ORCAConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    placement: PlacementConfig = field(default_factory=PlacementConfig)
    recording: RecordingConfig = field(default_factory=RecordingConfig)
    density: DensityConfig = field(default_factory=DensityConfig)

    # ---------------------------------------------------------------- derived values
    @property
    def max_steps(self) -> int:
        """Steps after which the episode times out (t >= time_limit)."""
        return int(math.ceil(self.time_limit / self.time_step - 1e-9))

    @property
    def action_count(self) -> int:
        """Discrete actions: the stop plus n_speeds × n_headings velocities (SPEC §1.5)."""
        return 1 + self.n_speeds * self.n_headings

    def step_discount(self, gamma: float) -> float:
        """γ̄ = γ^{Δt·v_pref}: the discount of one step for a discount ``gamma`` per second at v_pref."""
        return gamma ** (self.time_step * self.robot.v_pref)

    @property
    def robot_start(self) -> tuple[float, float]:
        return tuple(self.robot.start) if self.robot.start is not None else (0.0, -self.circle_radius)

    @property
    def robot_goal(self) -> tuple[float, float]:
        return tuple(self.robot.goal) if self.robot.goal is not None else (0.0, self.circle_radius)

    # ---------------------------------------------------------------- building
    def __post_init__(self) -> None:  # every EnvConfig is checked once, when it is made
        as_declared(self, EnvConfig)  # a hand-built one too: lists as tuples, ints as floats where declared
        self.validate()

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | None = None, **overrides: Any) -> "EnvConfig":
        """A checked config from a nested mapping or DictConfig (e.g. parsed YAML) plus overrides, which
        merge key by key (robot={"radius": 0.4} keeps the other robot keys)."""
        return typed(cls, merge(data or {}, overrides) if overrides else data or {}, prefix="env")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def validate(self) -> None:
        """Raises :class:`ConfigError` naming the first invalid key."""
        if self.scenario not in SCENARIOS:
            raise ConfigError(
                f"env.scenario: unknown scenario {self.scenario!r}; known: {sorted(SCENARIOS)}"
            )
        check_positive("env.time_step", self.time_step)
        check_positive("env.time_limit", self.time_limit)
        check_positive("env.circle_radius", self.circle_radius)
        check_non_negative("env.discomfort_dist", self.discomfort_dist)
        check_int_at_least("env.history", self.history, 1)
        check_int_at_least("env.n_speeds", self.n_speeds, 1)
        check_int_at_least("env.n_headings", self.n_headings, 1)
        if self.n_dynamic is not None:
            check_int_at_least("env.n_dynamic", self.n_dynamic, 0)
        if self.n_static is not None:
            check_int_at_least("env.n_static", self.n_static, 0)
        if self.action_mode not in ("discrete", "continuous"):
            raise ConfigError(
                f"env.action_mode: must be 'discrete' or 'continuous', got {self.action_mode!r}"
            )
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise ConfigError(f"env.seed: must be a non-negative integer, got {self.seed!r}")
        for name, agent in (("robot", self.robot), ("human", self.human)):
            check_positive(f"env.{name}.radius", agent.radius)
            check_positive(f"env.{name}.v_pref", agent.v_pref)
            if agent.radius >= self.circle_radius:  # no world can hold it: say so, not "lower n_dynamic"
                raise ConfigError(f"env.{name}.radius: must be smaller than env.circle_radius "
                                  f"({self.circle_radius} m), got {agent.radius!r}")
        for key in ("v_pref_range", "radius_range"):
            low_high = getattr(self.human, key)
            if (len(low_high) != 2 or not all(is_number(v) and v > 0 for v in low_high)
                    or low_high[0] > low_high[1]):
                raise ConfigError(f"env.human.{key}: must be [low, high] with 0 < low <= high, got {list(low_high)!r}")
        if self.human.randomize_attributes and self.human.radius_range[1] >= self.circle_radius:
            raise ConfigError(f"env.human.radius_range: must lie below env.circle_radius ({self.circle_radius} m), "
                              f"got {list(self.human.radius_range)!r}")
        if self.robot.kinematics not in KINEMATICS:
            raise ConfigError(f"env.robot.kinematics: unknown kinematics {self.robot.kinematics!r}; known: "
                              f"{', '.join(KINEMATICS)}")
        c = self.robot.rotation_constraint
        if not is_number(c) or not 0 < c <= math.pi:
            raise ConfigError(f"env.robot.rotation_constraint: must lie in (0, π] rad, got {c!r}")
        if self.human.policy not in HUMAN_POLICIES:
            raise ConfigError(f"env.human.policy: unknown human policy {self.human.policy!r}; known: "
                              f"{', '.join(HUMAN_POLICIES)}")
        for key in ("start", "goal"):
            value = getattr(self.robot, key)
            if value is not None and (len(value) != 2 or not all(is_number(v) for v in value)):
                raise ConfigError(f"env.robot.{key}: must be a pair of numbers, got {value!r}")
        check_positive("env.orca.neighbor_dist", self.orca.neighbor_dist)
        check_int_at_least("env.orca.max_neighbors", self.orca.max_neighbors, 1)
        check_positive("env.orca.time_horizon", self.orca.time_horizon)
        check_positive("env.orca.time_horizon_obst", self.orca.time_horizon_obst)
        check_non_negative("env.orca.radius_margin", self.orca.radius_margin)
        self.reward.validate("env.reward")
        p = self.placement
        check_non_negative("env.placement.start_noise", p.start_noise)
        check_non_negative("env.placement.clearance", p.clearance)
        check_positive("env.placement.static_disk_radius", p.static_disk_radius)
        check_non_negative("env.placement.group_disk_radius", p.group_disk_radius)
        check_non_negative("env.placement.jitter", p.jitter)
        check_positive("env.placement.row_spacing", p.row_spacing)
        check_positive("env.placement.row_gap", p.row_gap)
        check_positive("env.placement.concave_radius", p.concave_radius)
        check_positive("env.placement.square_width", p.square_width)
        check_int_at_least("env.placement.max_tries", p.max_tries, 1)
        check_int_at_least("env.placement.max_world_tries", p.max_world_tries, 1)
        r = self.recording
        check_positive("env.recording.seconds_per_frame", r.seconds_per_frame)
        check_positive("env.recording.robot_distance", r.robot_distance)
        check_non_negative("env.recording.path_jitter", r.path_jitter)
        if not is_number(r.path_angle) or not 0 <= r.path_angle <= math.pi / 2:
            raise ConfigError(f"env.recording.path_angle: must lie in [0, π/2] rad, got {r.path_angle!r}")
        if r.max_people is not None:
            check_int_at_least("env.recording.max_people", r.max_people, 1)
        for name in ("dynamic", "static"):
            value = getattr(self.density, name)
            key = f"env.density.{name}"
            if (not isinstance(value, (list, tuple)) or len(value) != 2
                    or any(isinstance(v, bool) or not isinstance(v, int) for v in value)):
                raise ConfigError(f"{key}: must be [lowest, highest], two whole numbers, got {value!r}")
            if not 0 <= value[0] <= value[1]:
                raise ConfigError(f"{key}: must be [lowest, highest] with 0 <= lowest <= highest, got {list(value)}")
        if self.density.dynamic[1] + self.density.static[1] == 0:
            raise ConfigError("env.density: both ranges are [0, 0]: no world would hold a human")
        replayed = getattr(SCENARIOS[self.scenario], "replayed", False)
        if replayed and self.human.policy != "replay":
            raise ConfigError(f"env.human.policy: scenario {self.scenario!r} replays recorded pedestrians; set "
                              f"env.human.policy=replay (env=eth_ucy does), got {self.human.policy!r}")
        if not replayed and self.human.policy == "replay":
            raise ConfigError(f"env.human.policy: replay needs a recorded scenario (eth, hotel, univ, zara1, zara2, "
                              f"eth_ucy_loo), got scenario {self.scenario!r}")
        SCENARIOS[self.scenario].check_counts(self)


def env_config_names() -> list[str]:
    """Names of the env configs shipped in ``configs/env``."""
    return shipped_names("env")


def load_env_config(name_or_path: str = "default", overrides: Mapping[str, Any] | None = None) -> EnvConfig:
    """An env config by shipped name (``configs/env/<name>.yaml``) or YAML path, plus overrides.

    ``overrides`` maps dotted keys to values, e.g. ``{"n_dynamic": 10, "robot.radius": 0.4}``.
    """
    return EnvConfig.from_dict(with_dotted(load_group_yaml("env", name_or_path), overrides or {}, "env"))
