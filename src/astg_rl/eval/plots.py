"""Figures of the evaluation: outcome bars per scenario and metric curves across crowd sizes."""

from __future__ import annotations

from typing import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from astg_rl.io import atomic_write  # noqa: E402

Results = Mapping[str, Mapping[str, Mapping[str, float]]]  # {method: {scenario label: metrics}}
OUTCOMES = (("success", "tab:green"), ("collision", "tab:red"), ("timeout", "tab:orange"))


def plot_outcomes(results: Results, labels: Sequence[str], path: str) -> str:
    """One panel per scenario; per method, bars of success, collision and timeout rates."""
    methods = list(results)
    cols = min(3, len(labels))
    rows = int(np.ceil(len(labels) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    x = np.arange(len(methods))
    width = 0.8 / len(OUTCOMES)
    for ax, label in zip(axes.flat, labels):
        for i, (key, colour) in enumerate(OUTCOMES):
            values = [results[m].get(label, {}).get(key, np.nan) for m in methods]
            ax.bar(x + (i - 1) * width, values, width, color=colour, label=key)
        ax.set_title(f"scenario {label}")
        ax.set_xticks(x, methods, rotation=30, ha="right", fontsize=8)
        ax.set_ylim(0, 1)
    for ax in list(axes.flat)[len(labels):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8)
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=100))
    plt.close(fig)
    return path


CURVE_GROUPS = (("dynamic humans n", ("5", "10", "15"), (5, 10, 15)),
                ("5 dynamic + m static", ("5+2", "5+4", "5+8"), (2, 4, 8)))
CURVE_METRICS = (("success", "success"), ("discomfort", "Disc."), ("t_weighted", "t_weighted.nav (s)"))


def plot_curves(results: Results, path: str) -> str:
    """success, Disc. and t_weighted against the crowd size, for the dynamic and the static series."""
    fig, axes = plt.subplots(len(CURVE_METRICS), len(CURVE_GROUPS), figsize=(9, 8), squeeze=False)
    for col, (title, labels, sizes) in enumerate(CURVE_GROUPS):
        for row, (key, name) in enumerate(CURVE_METRICS):
            ax = axes[row, col]
            for method, by_label in results.items():
                values = [by_label.get(label, {}).get(key, np.nan) for label in labels]
                if not all(np.isnan(v) for v in values):
                    ax.plot(sizes, values, marker="o", label=method)
            ax.set_xticks(sizes)
            ax.set_xlabel(title)
            ax.set_ylabel(name)
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=100))
    plt.close(fig)
    return path
