"""Figures of the evaluation: outcome bars per scenario and metric curves across crowd sizes."""

from __future__ import annotations

import itertools
from typing import Any, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from astg_rl.eval.tables import method_family  # noqa: E402
from astg_rl.io import atomic_write  # noqa: E402

Results = Mapping[str, Mapping[str, Mapping[str, float]]]  # {method: {scenario label: metrics}}
OUTCOMES = (("success", "tab:green"), ("collision", "tab:red"), ("timeout", "tab:orange"))


def _mean_std(value) -> tuple[float, float]:
    """A metric cell as (mean, std): a (mean, std) pair of :func:`over_seeds`, or a number with std NaN."""
    if isinstance(value, (tuple, list)):  # a list: the pair as read back from metrics.json
        mean, std = value
        return (np.nan if mean is None else float(mean)), (np.nan if std is None else float(std))
    return (np.nan if value is None else float(value)), np.nan


def _means_and_errors(cells) -> tuple[list[float], list[float]]:
    """(means, error bars) of :func:`_mean_std` cells; no std (one seed, a plain number) is a bar of 0."""
    return [m for m, _ in cells], [0.0 if np.isnan(s) else s for _, s in cells]


def plot_outcomes(results: Results, labels: Sequence[str], path: str) -> str:
    """One panel per scenario; per method, bars of success, collision and timeout rates (a row of
    several seeds: the mean, with the std over seeds as an error bar)."""
    methods = list(results)
    cols = min(3, len(labels))
    rows = int(np.ceil(len(labels) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    x = np.arange(len(methods))
    width = 0.8 / len(OUTCOMES)
    for ax, label in zip(axes.flat, labels):
        for i, (key, colour) in enumerate(OUTCOMES):
            means, errors = _means_and_errors([_mean_std(results[m].get(label, {}).get(key)) for m in methods])
            ax.bar(x + (i - 1) * width, means, width, color=colour, label=key, yerr=errors,
                   error_kw={"elinewidth": 0.8})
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
    """success, Disc. and t_weighted against the crowd size, for the dynamic and the static series.

    A row of several seeds is drawn as its mean with the std over seeds as error bars; a "<METHOD>
    (paper)" row is dashed, in the colour of our row of the same method."""
    fig, axes = plt.subplots(len(CURVE_METRICS), len(CURVE_GROUPS), figsize=(10, 9), squeeze=False)
    colours: dict[str, str] = {}
    palette = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    cycle = (palette[i % len(palette)] for i in itertools.count())
    for method in results:  # ours first, so that a paper row takes its method's colour
        if not method.endswith(" (paper)"):
            colours.setdefault(method_family(method), next(cycle))
    for method in results:
        colours.setdefault(method_family(method), next(cycle))
    for col, (title, labels, sizes) in enumerate(CURVE_GROUPS):
        for row, (key, name) in enumerate(CURVE_METRICS):
            ax = axes[row, col]
            for method, by_label in results.items():
                means, errors = _means_and_errors([_mean_std(by_label.get(label, {}).get(key)) for label in labels])
                if all(np.isnan(m) for m in means):
                    continue
                paper = method.endswith(" (paper)")
                ax.errorbar(sizes, means, yerr=errors,
                            marker="s" if paper else "o", linestyle="--" if paper else "-", capsize=2,
                            color=colours[method_family(method)], label=method)
            ax.set_xticks(sizes)
            ax.set_xlabel(title)
            ax.set_ylabel(name)
    legend: dict[str, Any] = {}  # one entry per row drawn in any panel
    for ax in axes.flat:
        for handle, name in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(name, handle)
    names = [name for name in results if name in legend]  # in the rows' order: a paper row under its method
    fig.legend([legend[name] for name in names], names, loc="lower center", ncol=4, fontsize=8)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=100))
    plt.close(fig)
    return path
