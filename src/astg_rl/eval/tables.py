"""Markdown tables of metrics."""

from __future__ import annotations

import math
from typing import Mapping, Sequence

COLUMNS = (
    ("success", "success", "{:.2f}"),
    ("collision", "collision", "{:.2f}"),
    ("timeout", "timeout", "{:.2f}"),
    ("discomfort", "Disc.", "{:.2f}"),
    ("t_succ", "t_succ.nav", "{:.2f}"),
    ("t_weighted", "t_weighted.nav", "{:.2f}"),
    ("discounted_return", "return", "{:.3f}"),
    ("min_separation", "min sep.", "{:.2f}"),
    ("path_length", "path", "{:.2f}"),
    ("personal_space", "personal space", "{:.2f}"),
    ("path_irregularity", "irregularity (rad/m)", "{:.2f}"),
    ("jerk", "jerk (m/s³)", "{:.1f}"),
)


def _cell(value: float, fmt: str) -> str:
    return "–" if value is None or (isinstance(value, float) and math.isnan(value)) else fmt.format(value)


def metrics_table(rows: Mapping[str, Mapping[str, float]], columns: Sequence[tuple[str, str, str]] = COLUMNS) -> str:
    """One markdown row per method: {method: metrics} -> table text."""
    head = "| method | " + " | ".join(title for _, title, _ in columns) + " |"
    rule = "|---|" + "---|" * len(columns)
    lines = [head, rule]
    for method, metrics in rows.items():
        lines.append(f"| {method} | " + " | ".join(_cell(metrics.get(k), f) for k, _, f in columns) + " |")
    return "\n".join(lines)


PAPER_METRICS = (("discomfort", "Disc.", "{:.2f}"), ("t_succ", "t_succ.nav", "{:.2f}"),
                 ("t_weighted", "t_weighted.nav", "{:.2f}"))
RATE_METRICS = (("success", "success", "{:.2f}"), ("collision", "collision", "{:.2f}"),
                ("timeout", "timeout", "{:.2f}"))


def grouped_table(results: Mapping[str, Mapping[str, Mapping[str, float]]], labels: Sequence[str],
                  metrics: Sequence[tuple[str, str, str]] = PAPER_METRICS) -> str:
    """The paper's layout: one row per method, for each metric one column per scenario label.

    results: {method: {scenario label: metrics}}; missing cells print "–".
    """
    head = "| method | " + " | ".join(f"{title} {label}" for _, title, _ in metrics for label in labels) + " |"
    rule = "|---|" + "---|" * (len(metrics) * len(labels))
    lines = [head, rule]
    for method, by_label in results.items():
        cells = [_cell(by_label.get(label, {}).get(key), fmt) for key, _, fmt in metrics for label in labels]
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
