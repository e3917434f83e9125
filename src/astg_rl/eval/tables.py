"""Markdown tables of metrics."""

from __future__ import annotations

import math
import re
import statistics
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


def _missing(value) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def _cell(value, fmt: str) -> str:
    """A number, or a (mean, std) pair as "mean ± std" (just the mean when one seed had a value);
    "–" when missing."""
    if isinstance(value, tuple):
        mean, std = value
        if _missing(mean):
            return "–"
        return fmt.format(mean) if _missing(std) else f"{fmt.format(mean)} ± {fmt.format(std)}"
    return "–" if _missing(value) else fmt.format(value)


# run folders named <method>-s<seed>, and their rows acting otherwise than trained: "<method>-s<seed> (query_env)"
SEEDED = re.compile(r"^(?P<method>.+?)-s(?P<seed>\d+)(?P<variant> \([^()]+\))?$")


def seed_groups(names) -> dict[str, list[str]]:
    """{method: its run names} for every method with runs of two or more seeds among ``names``
    (``<method>-s<seed>``; ``<method>-s<seed> (variant)`` folds into "<method> (variant)")."""
    groups: dict[str, list[str]] = {}
    for name in names:
        match = SEEDED.match(name)
        if match:
            groups.setdefault(match["method"] + (match["variant"] or ""), []).append(name)
    return {method: runs for method, runs in groups.items() if len(runs) >= 2}


def over_seeds(results: Mapping[str, Mapping[str, Mapping[str, float]]]) -> dict[str, dict[str, dict[str, tuple]]]:
    """{"<method> (n seeds)": {label: {metric: (mean, std)}}} for each of :func:`seed_groups`; std is the
    sample standard deviation over seeds, and a metric missing in one seed (no success to time) is
    averaged over the others."""
    out: dict[str, dict[str, dict[str, tuple]]] = {}
    for method, names in seed_groups(results).items():
        row: dict[str, dict[str, tuple]] = {}
        for label in results[names[0]]:
            row[label] = {}
            for key in results[names[0]][label]:
                values = [results[n][label][key] for n in names if not _missing(results[n].get(label, {}).get(key))]
                row[label][key] = (statistics.fmean(values) if values else float("nan"),
                                   statistics.stdev(values) if len(values) > 1 else float("nan"))
        out[f"{method} ({len(names)} seeds)"] = row
    return out


def one_row_per_method(results: Mapping[str, Mapping]) -> dict[str, Mapping]:
    """{method: row} in the order of ``results``, the runs of each of :func:`seed_groups` replaced by their
    :func:`over_seeds` row ("<method> (n seeds)") where the first of them stood."""
    seeds, groups = over_seeds(results), seed_groups(results)
    first = {names[0]: f"{method} ({len(names)} seeds)" for method, names in groups.items()}
    grouped = {name for names in groups.values() for name in names}
    rows: dict[str, Mapping] = {}
    for name, row in results.items():
        if name in first:
            rows[first[name]] = seeds[first[name]]
        elif name not in grouped:
            rows[name] = row
    return rows


# The SARL paper's LM-SARL (SARL with a local map of the humans around each human) is CrowdNav's SARL
# with_om, our om_sarl.
FAMILY_ALIASES = {"lmsarl": "omsarl"}


def method_family(name: str) -> str:
    """"astg (3 seeds)", "astg-s0", "ASTG (paper)" -> "astg"; "SG-DQN (paper)", "sgdqn-s0" -> "sgdqn"."""
    name = re.sub(r" \(.*\)$", "", name)
    match = SEEDED.match(name)
    family = (match["method"] if match else name).lower().replace("-", "").replace("_", "")
    return FAMILY_ALIASES.get(family, family)


def beside_paper(ours: Mapping[str, Mapping], paper: Mapping[str, Mapping]) -> dict[str, Mapping]:
    """Our rows in their order, each method's paper row right after it ("astg (3 seeds)", "ASTG (paper)",
    ...); paper rows of methods we did not run come last."""
    by_family = {method_family(name): name for name in paper}
    shown: dict[str, Mapping] = {}
    for name, row in ours.items():
        shown[name] = row
        mine = by_family.get(method_family(name))
        if mine is not None and mine not in shown:
            shown[mine] = paper[mine]
    shown.update({name: row for name, row in paper.items() if name not in shown})
    return shown


CROWDNAV_COLUMNS = (("success", "success", "{:.2f}"), ("collision", "collision", "{:.2f}"),
                    ("t_succ", "t_succ.nav", "{:.2f}"), ("discounted_return", "return", "{:.3f}"),
                    ("discomfort", "Disc.", "{:.2f}"))  # the columns of the SARL paper's tables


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


def grouped_table(results: Mapping[str, Mapping[str, Mapping[str, float]]], labels: Sequence[str]) -> str:
    """The paper's layout: one row per method, for each of its metrics (Disc., t_succ.nav, t_weighted.nav) one
    column per scenario label.

    results: {method: {scenario label: metrics}}; missing cells print "–".
    """
    head = "| method | " + " | ".join(f"{title} {label}" for _, title, _ in PAPER_METRICS for label in labels) + " |"
    rule = "|---|" + "---|" * (len(PAPER_METRICS) * len(labels))
    lines = [head, rule]
    for method, by_label in results.items():
        cells = [_cell(by_label.get(label, {}).get(key), fmt) for key, _, fmt in PAPER_METRICS for label in labels]
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def outcomes_table(results: Mapping[str, Mapping[str, Mapping[str, float]]], labels: Sequence[str]) -> str:
    """Success / collision / timeout in one cell per scenario label, one row per method ("mean ± std"
    parts for the rows of :func:`over_seeds`)."""
    head = "| method | " + " | ".join(labels) + " |"
    rule = "|---|" + "---|" * len(labels)
    lines = [head, rule]
    for method, by_label in results.items():
        cells = [" / ".join(_cell(by_label.get(label, {}).get(key), fmt) for key, _, fmt in RATE_METRICS)
                 for label in labels]
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


REAL_METRICS = (("t_weighted", "t_w", "{:.2f}"), ("discomfort", "Disc.", "{:.2f}"), ("min_separation", "sep.", "{:.2f}"),
                ("personal_space", "p.s.", "{:.2f}"))  # beside the outcomes, per recorded scene


def real_table(results: Mapping[str, Mapping[str, Mapping[str, float]]], labels: Sequence[str],
               worlds: Mapping[str, int]) -> str:
    """The real-crowds layout: one row per method; per scene (``labels``, each with its number of test
    ``worlds`` in the header) success / collision / timeout in one cell, then t_weighted.nav, Disc.,
    minimum separation and personal space."""
    head = "| method | " + " | ".join(
        f"{label} ({worlds[label]} worlds) S / C / T | " + " | ".join(f"{title} {label}" for _, title, _ in REAL_METRICS)
        for label in labels) + " |"
    rule = "|---|" + "---|" * ((1 + len(REAL_METRICS)) * len(labels))
    lines = [head, rule]
    for method, by_label in results.items():
        cells = []
        for label in labels:
            metrics = by_label.get(label, {})
            cells.append(" / ".join(_cell(metrics.get(key), fmt) for key, _, fmt in RATE_METRICS))
            cells.extend(_cell(metrics.get(key), fmt) for key, _, fmt in REAL_METRICS)
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
