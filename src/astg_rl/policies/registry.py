"""The untrained baselines' names (``astg-eval --baselines``): torch-free, each imported on first lookup
from :mod:`astg_rl.policies.baselines` as ``BASELINES[name](cfg, action_table=None, **kwargs)``."""

from __future__ import annotations

from astg_rl.config import ConfigError
from astg_rl.lazy import Lazy, Registry

BASELINES = Registry({
    "orca": Lazy("astg_rl.policies.baselines:orca_baseline"),  # the ORCA robot (safety_space=...)
    "straight": Lazy("astg_rl.policies.baselines:straight_baseline"),  # straight to the goal at v_pref
})


def check_baseline(name: str, flag: str = "policy") -> None:
    """ConfigError naming ``flag`` when ``name`` is not a baseline."""
    if name not in BASELINES:
        raise ConfigError(f"{flag}: unknown baseline {name!r}; known: {sorted(BASELINES)}")
