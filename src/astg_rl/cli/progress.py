"""``astg-progress``: time to quality of training runs, from their log.csv (a table and a plot).

    astg-progress checkpoints/astg-s0 experiments/fast-sweep/A-il1000x20-rl1000x20 --out fig.png
    astg-progress runs/a runs/b --labels fast "full protocol" --minutes 30
    astg-progress checkpoints/* --summary                 # one row per run
    astg-progress checkpoints/paper/* --curves curves.png # success, collisions, timeouts, t_weighted,
                                                          # return and loss against RL episodes
    astg-progress checkpoints/* --summary --write training.md   # the table into a file, atomically

Prints, per run, every validation (RL episode, wall-clock minute, success, t_weighted.nav) and the
first one that meets ``--success`` and ``--t-weighted`` (the paper's ASTG row for 5 humans by default);
``--out`` also draws validation success and t_weighted against minutes; ``--curves`` draws the
learning curves of every run on one figure against RL episodes; ``--write`` puts the table in a file
(written whole or not at all) instead of on stdout.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from astg_rl.cli import one_line_errors
from astg_rl.config import ConfigError
from astg_rl.eval.progress import (
    CURVES, best_validation, first_reaching, plot_learning_curves, plot_time_to_quality, read_best_rule, read_reached,
    read_series, read_test, read_loads, read_validations, summary_table,
)
from astg_rl.io import atomic_write, ensure_writable
from astg_rl.run_files import BEST_RULES, LOG


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="astg-progress", description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+",
                        help="run folders (each with its log.csv), or a sweep's folder (its run folders)")
    parser.add_argument("--labels", nargs="+", default=None, help="one label per run (default: folder names)")
    parser.add_argument("--minutes", type=float, default=None, help="show the first N minutes only")
    parser.add_argument("--success", type=float, default=0.99, help="target validation success")
    parser.add_argument("--t-weighted", type=float, default=11.45, help="target validation t_weighted.nav (s)")
    parser.add_argument("--out", default=None, help="PNG of validation success and t_weighted against minutes")
    parser.add_argument("--curves", default=None, metavar="PNG",
                        help="PNG of the learning curves against RL episodes: validation success, collision, "
                             "timeout, t_weighted, discounted return, and the training loss")
    parser.add_argument("--summary", action="store_true",
                        help="one row per run (best and last validation, the run's own test) instead of every validation")
    parser.add_argument("--write", default=None, metavar="MD",
                        help="write the table to this file (atomically) instead of stdout")
    return parser


SWEEP_FILES = ("multirun.yaml", ".failed")  # what a sweep keeps beside its run folders (cli/sweep.py)


def expand_runs(paths: list[str]) -> list[str]:
    """The run folders the paths name: a sweep's folder (no log.csv of its own, run folders inside) stands
    for its runs, and a sweep's own files beside them (multirun.yaml, .failed: ``checkpoints/paper/*``)
    are passed over; anything else is taken as a run (and refused in one line if it is none)."""
    runs = []
    for path in map(Path, paths):
        if path.name in SWEEP_FILES and path.parent.joinpath(SWEEP_FILES[0]).exists():
            continue
        inside = sorted(p for p in path.iterdir() if (p / LOG).is_file()) if path.is_dir() and not (path / LOG).exists() else []
        runs += [str(p) for p in inside] if inside else [str(path)]
    return runs


@one_line_errors("astg-progress")
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    args.runs = expand_runs(args.runs)
    labels = args.labels or [Path(r).name for r in args.runs]
    if len(labels) != len(args.runs):
        raise ConfigError(f"--labels: {len(labels)} labels for {len(args.runs)} runs")
    repeated = sorted({label for label in labels if labels.count(label) > 1})
    if repeated:  # one row per label: a repeated one would hide a run
        raise ConfigError(f"--labels: runs share the label(s) {repeated}; give each run its own with --labels")
    if args.minutes is not None and args.minutes <= 0:
        raise ConfigError(f"--minutes: must be > 0, got {args.minutes}")
    for path in (args.out, args.curves, args.write):
        if path:
            ensure_writable(str(Path(path).resolve().parent))  # the file's folder (the file may exist)
    runs = {label: read_validations(run) for label, run in zip(labels, args.runs)}
    lines = []  # the table: printed, or written by --write
    if args.summary:
        lines.append(summary_table(runs, {label: read_test(run) for label, run in zip(labels, args.runs)},
                                   {label: read_reached(run) for label, run in zip(labels, args.runs)},
                                   {label: read_loads(run) for label, run in zip(labels, args.runs)},
                                   {label: read_best_rule(run) for label, run in zip(labels, args.runs)}))
    for (label, vals), run in zip(({} if args.summary else runs).items(), args.runs):
        shown = [v for v in vals if args.minutes is None or v.minute <= args.minutes]
        hit = first_reaching(shown, args.success, args.t_weighted)
        reached = (f"first meets success >= {args.success} and t_weighted <= {args.t_weighted} s at episode "
                   f"{hit.episode}, minute {hit.minute:.1f}" if hit else
                   f"never meets success >= {args.success} and t_weighted <= {args.t_weighted} s")
        worlds = sorted({w for v in shown for w in v.worlds if w}, key=lambda w: (len(w), w))  # val_scenarios
        lines.append(f"\n{label}: {reached}\n\n| RL episode | minute | success | t_weighted (s) |"
                     + "".join(f" success [{w}] |" for w in worlds) + "\n|---|---|---|---|" + "---|" * len(worlds))
        lines += [f"| {v.episode} | {v.minute:.1f} | {v.success:.2f} | {v.t_weighted:.2f} |"
                  + "".join(f" {v.worlds.get(w, {}).get('success', float('nan')):.2f} |" for w in worlds) for v in shown]
        if worlds:  # what each best.pt rule picks from these validations
            own = read_best_rule(run)
            mark = {rule: " (the run's own)" if rule == own else "" for rule in BEST_RULES}
            picks = [f"{rule}{mark[rule]}: RL episode {best_validation(shown, rule).episode}"
                     for rule in BEST_RULES] if shown else []
            if picks:
                lines.append(f"\nbest.pt by {'; by '.join(picks)}")
    if args.write:
        atomic_write(args.write, lambda tmp: Path(tmp).write_text("\n".join(lines) + "\n"))
        print(f"written {args.write}")
    elif lines:
        print("\n".join(lines))
    if args.out:
        plot_time_to_quality(runs, args.out, args.minutes, (args.success, args.t_weighted))
        print(f"\nwritten {args.out}")
    if args.curves:
        keys = [key for key, _ in CURVES]
        plot_learning_curves({label: read_series(run, keys) for label, run in zip(labels, args.runs)}, args.curves)
        print(f"\nwritten {args.curves}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
