"""How a value network acts: :class:`PlannerConfig` (what a checkpoint says besides its weights and its
env) and the planners' names. Torch-free, so that ``algorithm.planner`` is checked before the actor
(:class:`astg_rl.policies.lookahead.LookaheadActor`) is imported.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from astg_rl.config import check_in_unit_interval, check_int_at_least, check_one_of
from astg_rl.envs.config import RewardConfig

PLANNERS = ("value", "q_topk")  # how candidate actions are scored (see LookaheadActor)


@dataclass(frozen=True)
class PlannerConfig:
    """How a value network acts (SPEC §2): what a checkpoint says besides its weights and its env.

    ``gamma`` the discount per second at v_pref; ``planner`` one of :data:`PLANNERS`; ``top_k`` the
    actions SG-DQN refines; ``query_env`` whether the candidates see the simulator's next humans;
    ``reward`` the reward the lookahead estimates (the training reward, ``algorithm.reward``; None: the
    env's own).
    """

    gamma: float
    planner: str = "value"
    top_k: int = 10
    query_env: bool = False
    reward: RewardConfig | None = None

    @classmethod
    def from_algorithm(cls, algorithm: Any) -> "PlannerConfig":
        """The planner of an algorithm section: a config dataclass, or the mapping a checkpoint's config
        holds (a run from before ``query_env`` or ``reward``: false, None). ConfigError naming
        ``algorithm.<key>`` for a bad value."""
        get = algorithm.get if isinstance(algorithm, Mapping) else lambda key, default=None: getattr(algorithm, key, default)
        check_in_unit_interval("algorithm.gamma", get("gamma"), open_low=True)
        check_one_of("algorithm.planner", get("planner"), PLANNERS, "planner")
        check_int_at_least("algorithm.top_k", get("top_k"), 1)
        reward = get("reward", None)
        return cls(gamma=float(get("gamma")), planner=get("planner"), top_k=int(get("top_k")),
                   query_env=bool(get("query_env", False)),
                   reward=None if reward is None else RewardConfig.from_dict(reward, "algorithm.reward"))
