"""Evaluation: per-episode records, SPEC §4 metrics, the suite of the paper's scenarios, tables, plots.
Names are imported on first use."""

from astg_rl.lazy import lazy_exports

_EXPORTS = {"EpisodeTracker": "metrics", "evaluate_policy": "rollout", "metrics_table": "tables",
            "run_episodes": "rollout", "summarize": "metrics"}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
