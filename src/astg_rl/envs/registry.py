"""The scenario registry's table, below both the env config and the scenarios.

:data:`SCENARIOS` maps ``env.scenario`` names to :class:`~astg_rl.envs.scenarios.Scenario` instances;
:mod:`astg_rl.envs.scenarios` (and any plugin) fills it with :func:`register_scenario`, and
:meth:`~astg_rl.envs.config.EnvConfig.validate` reads it. Keeping the table here lets the scenarios
import the config they read without the config importing them back.
"""

from __future__ import annotations

from typing import Any

SCENARIOS: dict[str, Any] = {}  # name -> Scenario (astg_rl.envs.scenarios)


def register_scenario(cls: type) -> type:
    """Class decorator (or plain call) adding a scenario to :data:`SCENARIOS` under ``cls.name``."""
    SCENARIOS[cls.name] = cls()
    return cls
