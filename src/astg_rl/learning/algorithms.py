"""Algorithm registry: an algorithm is a config dataclass (its schedule) and a loss class.

    cfg = algorithm_config({"name": "deep_v", "rl_episodes": 200})   # validated, typed
    loss = make_loss(cfg, model, discount)                           # the registered loss class
    cfg.epsilon(episode), cfg.learning_rate(episode)                 # its exploration and lr schedules

Registered: ``deep_v`` (Deep V-learning with a one-step lookahead, SPEC §2: SARL, RGL, ASTG) and
``double_dqn`` (SG-DQN's double-DQN on a dueling Q-head with top-k planning, SPEC §3). The planner
the actor uses is a key of the config (``planner``), so a checkpoint says how to act with it.

Add an algorithm: a config dataclass (subclass :class:`DeepVConfig` to keep the schedule keys the
trainer reads, add your own), a loss class (subclass :class:`~astg_rl.learning.losses.TargetLoss`;
override ``from_config`` to read your keys) and :func:`register_algorithm`; then
``astg-train algorithm.name=<name>`` (or a YAML in ``configs/algorithm``) trains with it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from astg_rl.config import (
    BATCH_LIMIT, ConfigError, check_count, check_in_unit_interval, check_int_at_least, check_non_negative,
    check_one_of, check_positive, defaults_from_yaml, register_schema, typed,
)
from astg_rl.envs.config import RewardConfig
from astg_rl.lazy import Lazy, Loaded
from astg_rl.policies.planner import PLANNERS, PlannerConfig
from astg_rl.run_files import BEST_RULES

RL_OPTIMIZERS = ("adam", "sgd")  # RL's optimizers (algorithm.rl_optimizer)
IL_OPTIMIZERS = ("adam", "sgd")  # imitation's optimizers (algorithm.il_optimizer)


def target_period(update_episodes: int, rl_episodes: int, min_copies: int | None) -> int:
    """Episodes between target copies: ``update_episodes``, shortened so that a run of ``rl_episodes``
    copies at least ``min_copies`` times (None: no floor)."""
    if min_copies is None:
        return update_episodes
    return max(1, min(update_episodes, rl_episodes // min_copies))


def starts_with_imitation(imitation: bool, il_episodes: int) -> bool:
    """Whether a run with these ``algorithm`` keys starts with an imitation phase (none of 0 episodes)."""
    return bool(imitation) and il_episodes > 0


def check_validation_scenarios(labels) -> None:
    """ConfigError naming ``algorithm.val_scenarios`` for an entry that is no suite column, or a repeat."""
    from astg_rl.eval.columns import SCENARIO_LABELS

    labels = [str(label) for label in labels]
    unknown = [label for label in labels if label not in SCENARIO_LABELS]
    if unknown:
        raise ConfigError(f"algorithm.val_scenarios: unknown {unknown}; known suite columns: {SCENARIO_LABELS}")
    if len(set(labels)) != len(labels):
        raise ConfigError(f"algorithm.val_scenarios: a column listed twice in {list(labels)}")


@dataclass
@defaults_from_yaml("algorithm/deep_v.yaml")
class DeepVConfig:
    """Deep V-learning with a one-step lookahead (SPEC §2); the defaults are the SPEC's schedule."""

    name: str
    planner: str
    top_k: int
    query_env: bool
    gamma: float
    imitation: bool
    il_episodes: int
    il_epochs: int
    il_lr: float
    il_optimizer: str
    il_momentum: float
    il_safety_space: float
    keep_demonstrations: bool
    rl_episodes: int
    reward: dict | None
    lr: float
    rl_optimizer: str
    rl_momentum: float
    lr_end: float | None
    batch_size: int
    updates_per_episode: int
    buffer_size: int
    target_update_episodes: int
    min_target_copies: int | None
    sim_experience: int
    epsilon_start: float
    epsilon_end: float
    epsilon_decay_episodes: int
    val_every_episodes: int
    val_episodes: int
    val_scenarios: tuple[str | int, ...]  # suite labels; a number (15) is the label "15"
    best_by: str

    def validate(self) -> None:
        check_one_of("algorithm.planner", self.planner, PLANNERS, "planner")
        check_in_unit_interval("algorithm.gamma", self.gamma, open_low=True)
        check_positive("algorithm.il_lr", self.il_lr)
        check_one_of("algorithm.il_optimizer", self.il_optimizer, IL_OPTIMIZERS, "optimizer")
        check_in_unit_interval("algorithm.il_momentum", self.il_momentum)
        check_positive("algorithm.lr", self.lr)
        check_one_of("algorithm.rl_optimizer", self.rl_optimizer, RL_OPTIMIZERS, "optimizer")
        check_in_unit_interval("algorithm.rl_momentum", self.rl_momentum)
        if self.reward is not None:
            RewardConfig.from_dict(self.reward, "algorithm.reward")
        if self.min_target_copies is not None:
            check_int_at_least("algorithm.min_target_copies", self.min_target_copies, 1)
        check_int_at_least("algorithm.sim_experience", self.sim_experience, 0)
        if self.keep_demonstrations and not self.imitates:
            raise ConfigError("algorithm.keep_demonstrations: there are no demonstrations to keep without imitation "
                              f"(imitation: {self.imitation}, il_episodes: {self.il_episodes})")
        if self.sim_experience and not self.q_network:
            raise ConfigError(f"algorithm.sim_experience: simulated experience trains Q(s, a) of a Q-network "
                              f"(algorithm double_dqn); {self.name} learns V(s)")
        if self.lr_end is not None:
            check_non_negative("algorithm.lr_end", self.lr_end)
        check_non_negative("algorithm.il_safety_space", self.il_safety_space)
        for key in ("il_episodes", "il_epochs", "epsilon_decay_episodes"):
            check_count(f"algorithm.{key}", getattr(self, key), 0)
        for key in ("rl_episodes", "updates_per_episode", "target_update_episodes", "val_every_episodes", "val_episodes"):
            check_count(f"algorithm.{key}", getattr(self, key), 1)
        check_count("algorithm.batch_size", self.batch_size, 1, BATCH_LIMIT)
        for key in ("top_k", "buffer_size"):  # the buffer's size has the memory check
            check_int_at_least(f"algorithm.{key}", getattr(self, key), 1)
        check_one_of("algorithm.best_by", self.best_by, BEST_RULES, "rule")
        check_validation_scenarios(self.val_scenarios)
        check_in_unit_interval("algorithm.epsilon_start", self.epsilon_start)
        check_in_unit_interval("algorithm.epsilon_end", self.epsilon_end)

    q_network = False  # whether the algorithm learns Q(s, a) (an "action_value" head) rather than V(s)

    @property
    def planner_config(self) -> PlannerConfig:
        """How the run's actor acts (γ, planner, top-k, query_env, the training reward), as a checkpoint of
        it will (:func:`astg_rl.policies.trained.load_policy`)."""
        return PlannerConfig.from_algorithm(self)

    @property
    def train_reward(self) -> RewardConfig | None:
        """The reward the run trains on (None: the env's); evaluation always uses the env's."""
        return self.planner_config.reward

    @property
    def target_period(self) -> int:
        """Episodes between target copies: ``target_update_episodes``, shortened so that a run of
        ``rl_episodes`` copies at least ``min_target_copies`` times."""
        return target_period(self.target_update_episodes, self.rl_episodes, self.min_target_copies)

    @property
    def imitates(self) -> bool:
        """Whether the run starts with an imitation phase."""
        return starts_with_imitation(self.imitation, self.il_episodes)

    def learning_rate(self, episode: int) -> float:
        """The RL learning rate of the updates that follow RL episode ``episode`` (0-based): ``lr``, or
        ``lr + (lr_end - lr)·episode/rl_episodes`` (so the last episode's updates use the value one
        step short of ``lr_end``)."""
        if self.lr_end is None:
            return self.lr
        return self.lr + (self.lr_end - self.lr) * min(max(episode, 0) / self.rl_episodes, 1.0)

    def epsilon(self, episode: int) -> float:
        """ε of SPEC §2: linear from ``epsilon_start`` to ``epsilon_end`` over ``epsilon_decay_episodes``."""
        return linear_epsilon(episode, self.epsilon_start, self.epsilon_end, self.epsilon_decay_episodes)


@dataclass
@defaults_from_yaml("algorithm/double_dqn.yaml")
class DoubleDQNConfig(DeepVConfig):
    """SG-DQN's schedule (SPEC §3): double-DQN, top-k planning, no imitation, fewer updates."""

    name: str
    planner: str
    imitation: bool
    updates_per_episode: int
    target_update_episodes: int

    q_network = True


def linear_epsilon(episode: int, start: float = 0.5, end: float = 0.1, decay_episodes: int = 4000) -> float:
    """Linear from ``start`` to ``end`` over the first ``decay_episodes`` episodes, then ``end``."""
    if decay_episodes <= 0:
        return end
    frac = min(max(episode, 0) / decay_episodes, 1.0)
    return start + (end - start) * frac


class AlgorithmEntry:
    """A registered algorithm: its ``config`` dataclass (validate(), epsilon(episode), learning_rate(episode)
    and the DeepVConfig schedule keys: subclass DeepVConfig to have them) and its ``loss`` class (a
    :class:`~astg_rl.learning.losses.TargetLoss`, built with ``loss.from_config(value_network, discount,
    cfg)``; a class, or a :class:`Lazy` imported when the loss is made)."""

    loss = Loaded()

    def __init__(self, config: type, loss: Any) -> None:
        self.config, self.loss = config, loss

    def __repr__(self) -> str:
        return f"AlgorithmEntry({self.config.__name__}, {self._loss!r})"


ALGORITHMS: dict[str, AlgorithmEntry] = {
    "deep_v": AlgorithmEntry(DeepVConfig, Lazy("astg_rl.learning.losses:DeepVLoss")),
    "double_dqn": AlgorithmEntry(DoubleDQNConfig, Lazy("astg_rl.learning.losses:DoubleDQNLoss")),
}
for _entry in ALGORITHMS.values():  # each algorithm's config dataclass: its section's schema in Hydra's ConfigStore
    register_schema(_entry.config)


def register_algorithm(name: str, config: type, loss: type) -> None:
    """Adds (or replaces) an algorithm; ``config().name`` should be ``name``; its config dataclass is
    stored in Hydra's ConfigStore as the schema its section is typed with."""
    ALGORITHMS[name] = AlgorithmEntry(register_schema(config), loss)


def algorithm_config(data: Mapping[str, Any]) -> Any:
    """The validated config dataclass of the algorithm named by ``data["name"]``."""
    data = dict(data)
    name = data.get("name")
    if name not in ALGORITHMS:
        raise ConfigError(f"algorithm.name: unknown algorithm {name!r}; known: {sorted(ALGORITHMS)}")
    cfg = typed(ALGORITHMS[name].config, data, prefix="algorithm")
    cfg.validate()
    return cfg


def make_loss(cfg: Any, value_network, discount: float):
    """The loss of the algorithm ``cfg.name`` around ``value_network`` (it holds the target copy)."""
    return ALGORITHMS[cfg.name].loss.from_config(value_network, discount, cfg)
