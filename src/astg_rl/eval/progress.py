"""Time to quality: the validations of training runs against wall-clock minutes, from their ``log.csv``;
and learning curves against RL episodes (:func:`read_series`, :func:`plot_learning_curves`).

A run's ``log.csv`` has rows ``step,key,value,wall_s`` (``wall_s`` counts from the start of the run,
imitation included, across resumes). :func:`read_validations` takes the ``eval/val_*`` rows of one run;
:func:`plot_time_to_quality` draws validation success and t_weighted.nav against minutes for several.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

from astg_rl.config import ConfigError
from astg_rl.eval.tables import SEEDED, method_family
from astg_rl.io import atomic_write
from astg_rl.run_files import BEST_RULES, CONFIG, LOG, PROVENANCE, SUMMARY, VAL_PREFIX, is_better, validation_score


@dataclass
class Validation:
    """One validation of a run: after ``episode`` RL episodes, ``minute`` minutes into the run; its
    training world's success, t_weighted and discounted return, and ``worlds``: the metrics of every world
    it validated on ("" the training world, else the suite column of ``algorithm.val_scenarios``)."""

    episode: int
    minute: float
    success: float
    t_weighted: float
    discounted_return: float = float("nan")
    worlds: dict[str, dict[str, float]] = field(default_factory=dict)


def read_validations(run_dir: str | Path) -> list[Validation]:
    """The validations in ``run_dir/log.csv``, in order; ConfigError if there is no readable log."""
    path = Path(run_dir) / LOG
    if not path.is_file():
        raise ConfigError(f"run {str(run_dir)!r}: no log.csv in it")
    by_step: dict[int, dict[str, float]] = {}
    try:
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                if row["key"].startswith(VAL_PREFIX):  # eval/val_success, eval/val_15/success, ...
                    world, _, metric = row["key"][len(VAL_PREFIX):].rpartition("/")
                    entry = by_step.setdefault(int(row["step"]), {"wall_s": float(row["wall_s"]), "worlds": {}})
                    entry["worlds"].setdefault(world, {})[metric] = float(row["value"])
                    entry["wall_s"] = float(row["wall_s"])
    except (KeyError, TypeError, ValueError, UnicodeDecodeError) as err:
        raise ConfigError(f"run {str(run_dir)!r}: log.csv is not a training log ({err})") from None
    nan = float("nan")
    validations = []
    for step, v in sorted(by_step.items()):
        worlds = {world: {"success": nan, "t_weighted": nan, "discounted_return": nan, **metrics}
                  for world, metrics in v["worlds"].items()}
        own = worlds.setdefault("", {"success": nan, "t_weighted": nan, "discounted_return": nan})
        validations.append(Validation(step, v["wall_s"] / 60, own["success"], own["t_weighted"],
                                      own["discounted_return"], worlds))
    return validations


def read_best_rule(run_dir: str | Path) -> str:
    """The rule the run picks best.pt by (``algorithm.best_by`` of its config.yaml; a run from before the
    key, or without a readable config: the SPEC's, ``training_world``)."""
    import yaml

    try:
        rule = (yaml.safe_load((Path(run_dir) / CONFIG).read_text()) or {}).get("algorithm", {}).get("best_by")
    except (OSError, yaml.YAMLError, AttributeError):
        rule = None
    return rule if rule in BEST_RULES else BEST_RULES[0]


def best_validation(validations: Sequence[Validation], rule: str = BEST_RULES[0]) -> Validation | None:
    """The validation best.pt holds under ``rule`` (``algorithm.best_by``), scored as the trainer scores it
    (:func:`astg_rl.run_files.validation_score`), the first of equals kept; None for no validation."""
    best, best_score = None, None
    for v in validations:
        score = validation_score(v.worlds or {"": vars(v)}, rule)
        if is_better(score, best_score):
            best, best_score = v, score
    return best


def read_reached(run_dir: str | Path) -> tuple[int, float] | None:
    """(RL episodes done, minutes into the run) at the latest ``train/episodes`` or validation row of
    ``run_dir/log.csv`` (a run still in imitation, or with no log: None)."""
    path = Path(run_dir) / LOG
    if not path.is_file():
        return None
    latest: tuple[int, float] | None = None
    try:
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                if row["key"] == "train/episodes" or row["key"].startswith(VAL_PREFIX):
                    here = (int(row["step"]), float(row["wall_s"]))
                    latest = here if latest is None or here > latest else latest
    except (KeyError, TypeError, ValueError, UnicodeDecodeError) as err:
        raise ConfigError(f"run {str(run_dir)!r}: log.csv is not a training log ({err})") from None
    return None if latest is None else (latest[0], latest[1] / 60)


def read_test(run_dir: str | Path) -> dict | None:
    """The run's own final test (summary.json's "test"), or None before the run has finished."""
    path = Path(run_dir) / SUMMARY
    try:
        return json.loads(path.read_text()).get("test") if path.is_file() else None
    except (ValueError, AttributeError) as err:
        raise ConfigError(f"run {str(run_dir)!r}: summary.json is not readable ({err})") from None


def read_loads(run_dir: str | Path) -> list[tuple[float, int]] | None:
    """(1-minute load average, cores) of the machine at each start and resume of the run, from its
    ``provenance.log`` (lines ``... load=<load>/<cores>``), or None for a run that has none."""
    path = Path(run_dir) / PROVENANCE
    if not path.is_file():
        return None
    try:
        lines = [line for line in path.read_text().splitlines() if line.strip()]
    except UnicodeDecodeError as err:
        raise ConfigError(f"run {str(run_dir)!r}: provenance.log is not text ({err})") from None
    loads = []
    for line in lines:
        field = next((f[len("load="):] for f in line.split() if f.startswith("load=")), None)
        try:
            load, cores = field.split("/")
            loads.append((float(load), int(cores)))
        except (AttributeError, ValueError):
            raise ConfigError(f"run {str(run_dir)!r}: provenance.log line {line!r} has no load=<load>/<cores>") from None
    return loads


def _loads(loads: list[tuple[float, int]] | None) -> str:
    if not loads:
        return "–"
    low, high = min(load for load, _ in loads), max(load for load, _ in loads)
    cores = "/".join(sorted({str(c) for _, c in loads}))
    return f"{len(loads)}, {low:.2f}–{high:.2f} / {cores}" if len(loads) > 1 else f"1, {low:.2f} / {cores}"


def _number(value: float | None) -> str:
    return "–" if value is None or value != value else f"{value:.2f}"


def summary_table(runs: Mapping[str, Sequence[Validation]], tests: Mapping[str, dict | None],
                  reached: Mapping[str, tuple[int, float] | None] | None = None,
                  loads: Mapping[str, list[tuple[float, int]] | None] | None = None,
                  rules: Mapping[str, str] | None = None) -> str:
    """One markdown row per run: its last RL episode and minute (``reached``, from :func:`read_reached`,
    else its last validation), the best validation as the trainer picks best.pt (by the run's own rule,
    ``rules``: :func:`read_best_rule`, default the SPEC's), the last validation, and the run's own test when
    it has one. Where a run validated on more than its training world, a column gives the RL episode each
    rule of :data:`~astg_rl.run_files.BEST_RULES` picks (what the rule changes). With ``loads`` (from
    :func:`read_loads`) for any run, a last column says in how many pieces the run trained and the
    machine's load at their starts (the load the wall time was measured under)."""
    reached, rules = reached or {}, rules or {}
    with_loads = any(v for v in (loads or {}).values())
    with_rules = any(len(v.worlds) > 1 for vals in runs.values() for v in vals)
    lines = ["| run | RL episodes | minutes | best validation: success / t_weighted (episode, minute) | "
             "last validation | own test: success / collision / timeout, t_weighted (episodes) |"
             + (f" best.pt by {' / '.join(BEST_RULES)}: RL episode |" if with_rules else "")
             + (" pieces, load at their starts / cores |" if with_loads else ""),
             "|---|---|---|---|---|---|" + ("---|" if with_rules else "") + ("---|" if with_loads else "")]
    for label, vals in runs.items():
        at = reached.get(label)
        picks = f" {' / '.join(str(best_validation(vals, rule).episode) if vals else '–' for rule in BEST_RULES)} |"
        tail = (picks if with_rules else "") + (f" {_loads((loads or {}).get(label))} |" if with_loads else "")
        if not vals:
            where = "– | –" if at is None else f"{at[0]} | {at[1]:.1f}"
            lines.append(f"| {label} | {where} | – | – | – |{tail}")
            continue
        best = best_validation(vals, rules.get(label, BEST_RULES[0]))
        last, test = vals[-1], tests.get(label)
        own = (f"{test['success']:.2f} / {test['collision']:.2f} / {test['timeout']:.2f}, "
               f"{_number(test['t_weighted'])} ({test['episodes']})" if test else "–")
        episode, minute = max((last.episode, last.minute), at or (0, 0.0))
        lines.append(f"| {label} | {episode} | {minute:.1f} | {best.success:.2f} / "
                     f"{_number(best.t_weighted)} ({best.episode}, {best.minute:.1f}) | {last.success:.2f} / "
                     f"{_number(last.t_weighted)} | {own} |{tail}")
    return "\n".join(lines)


def first_reaching(validations: Sequence[Validation], success: float, t_weighted: float) -> Validation | None:
    """The first validation with success ≥ ``success`` and t_weighted ≤ ``t_weighted``, or None."""
    return next((v for v in validations if v.success >= success and v.t_weighted <= t_weighted), None)


def plot_time_to_quality(runs: Mapping[str, Sequence[Validation]], path: str, minutes: float | None = None,
                         targets: tuple[float, float] | None = None) -> str:
    """Validation success (left) and t_weighted.nav (right) against wall-clock minutes, one line per
    run; ``targets`` (success, t_weighted) are drawn as dashed lines; the x axis stops at ``minutes``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
    for label, vals in runs.items():
        shown = [v for v in vals if minutes is None or v.minute <= minutes]
        x = [v.minute for v in shown]
        left.plot(x, [v.success for v in shown], marker="o", ms=3, label=label)
        right.plot(x, [v.t_weighted for v in shown], marker="o", ms=3, label=label)
    left.set(xlabel="wall-clock minutes (imitation included)", ylabel="validation success", ylim=(0, 1.02))
    right.set(xlabel="wall-clock minutes (imitation included)", ylabel="validation t_weighted.nav (s)")
    if targets is not None:
        left.axhline(targets[0], ls="--", c="grey", lw=1, label=f"target {targets[0]}")
        right.axhline(targets[1], ls="--", c="grey", lw=1, label=f"target {targets[1]} s")
    for ax in (left, right):
        if minutes is not None:
            ax.set_xlim(0, minutes)
        ax.grid(alpha=0.3)
    left.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=110))
    plt.close(fig)
    return path


# the panels of plot_learning_curves: (log.csv key, axis label)
CURVES = (("eval/val_success", "validation success"), ("eval/val_collision", "validation collision rate"),
          ("eval/val_timeout", "validation timeout rate"), ("eval/val_t_weighted", "validation t_weighted.nav (s)"),
          ("eval/val_discounted_return", "validation discounted return"), ("train/loss", "training loss (per round)"))


def read_series(run_dir: str | Path, keys: Sequence[str]) -> dict[str, list[tuple[int, float]]]:
    """{key: [(RL episode, value), ...]} of ``keys`` in ``run_dir/log.csv``, in episode order; one value per
    step, the last row of a step (a round logged again after a resume) winning."""
    path = Path(run_dir) / LOG
    if not path.is_file():
        raise ConfigError(f"run {str(run_dir)!r}: no log.csv in it")
    series: dict[str, dict[int, float]] = {key: {} for key in keys}
    try:
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                if row["key"] in series:
                    series[row["key"]][int(row["step"])] = float(row["value"])
    except (KeyError, TypeError, ValueError, UnicodeDecodeError) as err:
        raise ConfigError(f"run {str(run_dir)!r}: log.csv is not a training log ({err})") from None
    return {key: sorted(values.items()) for key, values in series.items()}


SEED_LINES = ("-", "--", ":", "-.")  # the line of a method's first, second, ... seed


def curve_styles(labels: Sequence[str]) -> dict[str, tuple[str, str]]:
    """{label: (colour, line style)}: one colour per method (``method_family``: "sarl-s0" and
    "sarl-s1 (in progress)" share one), and per seed of that method a line style, in seed order."""
    families = list(dict.fromkeys(method_family(label) for label in labels))
    seed = {label: int(m["seed"]) if (m := SEEDED.match(label)) else 0 for label in labels}
    styles = {}
    for label in labels:
        family = method_family(label)
        seeds = sorted({seed[other] for other in labels if method_family(other) == family})
        styles[label] = (f"C{families.index(family) % 10}", SEED_LINES[seeds.index(seed[label]) % len(SEED_LINES)])
    return styles


def plot_learning_curves(runs: Mapping[str, Mapping[str, Sequence[tuple[int, float]]]], path: str) -> str:
    """The :data:`CURVES` of several runs against RL episodes, one panel per series, one line per run
    (``runs``: {label: :func:`read_series` of the run}): a colour per method, a line style per seed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    styles = curve_styles(list(runs))
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5))
    for ax, (key, label) in zip(axes.flat, CURVES):
        for run, series in runs.items():
            points = series.get(key, [])
            colour, line = styles[run]
            ax.plot([e for e, _ in points], [v for _, v in points], marker="o" if key.startswith("eval/") else None,
                    ms=3, lw=1 if key.startswith("eval/") else 0.6, color=colour, ls=line, label=run)
        ax.set(xlabel="RL episodes", ylabel=label)
        if key == "train/loss":
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, format="png", dpi=110))
    plt.close(fig)
    return path
