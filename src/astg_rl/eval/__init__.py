"""Evaluation: per-episode records, SPEC §4 metrics, tables."""

from astg_rl.eval.metrics import EpisodeTracker, summarize
from astg_rl.eval.rollout import run_episodes
from astg_rl.eval.tables import metrics_table

__all__ = ["EpisodeTracker", "metrics_table", "run_episodes", "summarize"]
