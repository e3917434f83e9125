"""The env's registries, below both the env config and the code they name; torch-free.

- :data:`SCENARIOS` maps ``env.scenario`` names to :class:`~astg_rl.envs.scenarios.Scenario` instances;
  :mod:`astg_rl.envs.scenarios` and :mod:`astg_rl.envs.replay` (NumPy only) fill it with
  :func:`register_scenario` on its first read, and a plugin adds its own the same way.
- :data:`REWARDS` maps ``env.reward.kind`` names to reward functions (:mod:`astg_rl.envs.rewards`, torch),
  imported on their first lookup.

:meth:`~astg_rl.envs.config.EnvConfig.validate` reads both; keeping the tables here lets the scenarios
import the config they read without the config importing them back.
"""

from __future__ import annotations

from astg_rl.lazy import Lazy, Registry

SCENARIOS = Registry(fill=("astg_rl.envs.scenarios", "astg_rl.envs.replay"))  # name -> Scenario
REWARDS = Registry({  # name -> reward(cfg, StepEvents) -> [*L, 1] (astg_rl.envs.rewards.register_reward)
    "crowdnav": Lazy("astg_rl.envs.rewards:crowdnav_reward"),
    "sgd3qn": Lazy("astg_rl.envs.rewards:sgd3qn_reward"),
})


def register_scenario(cls: type) -> type:
    """Class decorator (or plain call) adding a scenario to :data:`SCENARIOS` under ``cls.name``."""
    SCENARIOS[cls.name] = cls()
    return cls
