"""Evaluation: per-episode records, SPEC §4 metrics, the suite of the paper's scenarios, tables, plots."""

from astg_rl.eval.metrics import EpisodeTracker, summarize
from astg_rl.eval.rollout import evaluate_policy, run_episodes
from astg_rl.eval.tables import metrics_table

__all__ = ["EpisodeTracker", "evaluate_policy", "metrics_table", "run_episodes", "summarize"]
