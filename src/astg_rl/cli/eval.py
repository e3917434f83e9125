"""``astg-eval``: trained runs and baselines on the paper's evaluation suite, same test worlds for all.

    astg-eval checkpoints/astg-s0 checkpoints/sarl-s0   # trained runs (best.pt) + ORCA + straight, every scenario
    astg-eval --scenarios 5 RO --episodes 200           # the baselines on a subset, fewer episodes
    astg-eval checkpoints/astg-s0 --no-baselines --published   # no baselines; the paper's numbers alongside
    astg-eval checkpoints/astg-s0 --render 3 --render-scenario CO --scenarios CO   # CO only, its episode 3 drawn
    astg-eval --render 3 --render-scenario CO --render-only    # only the render (here: the two baselines)
    astg-eval checkpoints/astg-s0 --out results/mine --resume  # continue a killed evaluation (--replace: redo it)

Writes into ``--out`` (default results/eval-<time>): table1.md and table2.md (the layout of the paper's
Tables I and II), outcomes.md (success / collision / timeout), metrics.csv and metrics.json (every
metric of every method × scenario), cost.md (minutes of one core per method), outcomes.png and
curves.png, and the renders (with ``--render-only``, just the renders). Bad input ends in one line
naming the problem.
"""

from __future__ import annotations

import argparse
import csv
import os
import shutil
import signal
import sys
import threading
import time
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import yaml

from astg_rl.checkpoint import existing_file
from astg_rl.cli import one_line_errors, quiet_torchrl
from astg_rl.config import (
    ConfigError, check_device, check_installed, check_non_negative, check_ray_address, import_plugins,
)
from astg_rl.envs.config import load_env_config
from astg_rl.eval.columns import JOB_BACKENDS, SCENARIO_LABELS, select_scenarios
from astg_rl.eval.job_cache import JobCache
from astg_rl.eval.published import published
from astg_rl.eval.tables import (
    COLUMNS, beside_paper, grouped_table, metrics_table, one_row_per_method, outcomes_table, over_seeds, real_table,
)
from astg_rl.io import atomic_write, ensure_writable, write_json
from astg_rl.policies.registry import BASELINES, check_baseline
from astg_rl.run_files import checkpoint_file

EXIT_INTERRUPTED = 130  # the shell's code for a command ended by Ctrl-C


def parse_overrides(items: list[str]) -> dict[str, object]:
    """``["n_dynamic=10", "robot.radius=0.4"]`` -> {"n_dynamic": 10, "robot.radius": 0.4}."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set {item!r}: expected key=value")
        out[key.strip()] = yaml.safe_load(value)
    return out


def build_parser() -> argparse.ArgumentParser:
    summary, examples = __doc__.split("\n\n")[:2]
    parser = argparse.ArgumentParser(
        prog="astg-eval", formatter_class=argparse.RawDescriptionHelpFormatter,
        usage="astg-eval [RUN ...] [--baselines NAME ...] [--scenarios LABEL ...] [--episodes N] [--out FOLDER] "
              "[options]",
        description=f"{summary.replace('``', '')}\n\nExamples:\n{examples}",
        epilog="Bad input ends in one line naming the problem (exit code 2). docs/evaluation.md has the rest.")
    parser.add_argument("runs", nargs="*", help="run folders or checkpoint files of trained models")
    parser.add_argument("--plugins", nargs="+", default=[], metavar="MODULE",
                        help="modules to import first (the models, layers, scenarios or rewards a checkpoint's "
                             "config names): a checkpoint never makes astg-eval import code itself")
    parser.add_argument("--baselines", nargs="+", default=None, metavar="NAME",
                        help=f"the untrained baselines to include ({', '.join(sorted(BASELINES))}; default orca "
                             f"straight)")
    parser.add_argument("--no-baselines", action="store_true", help="evaluate the given runs only, no baseline")
    parser.add_argument("--scenarios", nargs="+", default=None, metavar="LABEL",
                        help=f"suite columns to run (default all): {' '.join(SCENARIO_LABELS)}")
    parser.add_argument("--episodes", type=int, default=1000, help="test episodes per scenario")
    parser.add_argument("--batch", type=int, default=100, help="worlds stepped in parallel")
    parser.add_argument("--seed", type=int, default=0, help="seed of the test worlds (the same for every method)")
    parser.add_argument("--env", default="train_mix",
                        help="base env of every method (robot, humans, Δt, ...); the suite sets scenario and crowd")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a key of the base env, e.g. robot.radius=0.4 (repeatable)")
    parser.add_argument("--safety-space", type=float, default=0.0, help="ORCA robot safety space (m)")
    parser.add_argument("--published", action="store_true", help="show the paper's numbers (SPEC §5) alongside")
    parser.add_argument("--out", default=None, help="output folder (default results/eval-<time>)")
    parser.add_argument("--render", type=int, default=None, metavar="EPISODE",
                        help="also render this test episode for every method")
    parser.add_argument("--render-scenario", default="5", help="suite column of the rendered episode")
    parser.add_argument("--render-only", action="store_true", help="write the renders only, no evaluation")
    parser.add_argument("--no-gif", action="store_true", help="render the side-by-side PNG only")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--resume", action="store_true",
                        help="reuse the finished (method, scenario) jobs kept in <out>/jobs by an earlier, killed "
                             "evaluation with the same checkpoints, scenarios, episodes and seed")
    parser.add_argument("--replace", action="store_true",
                        help="--out holds an earlier evaluation: delete its results (tables, metrics, plots, "
                             "renders, stored jobs) first, so the folder holds this one alone")
    parser.add_argument("--query-env", action=argparse.BooleanOptionalAction, default=None,
                        help="every trained run's lookahead takes the humans' next states from the simulator "
                             "(CrowdNav's query_env); --no-query-env: at constant velocity (SPEC §2); default: as "
                             "each run was trained. A run acting otherwise than it was trained is named "
                             "'<run> (query_env)' or '<run> (constant velocity)'")
    parser.add_argument("--device", default="cpu",
                        help="where trained value networks score the lookahead (cpu, cuda, ...; ORCA stays on the CPU)")
    parser.add_argument("--workers", type=int, default=None,
                        help="processes for the (method, scenario) jobs, one thread each (default: the cores "
                             "with --device cpu, else 1: one process per accelerator); with --backend ray the "
                             "CPUs of a local Ray, with submitit the jobs at a time")
    parser.add_argument("--backend", default="local", choices=JOB_BACKENDS,
                        help="where the jobs run: local processes, Ray tasks (a local Ray, or --ray-address), "
                             "submitit jobs (SLURM where sbatch exists, else local processes); the metrics are "
                             "the same on each")
    parser.add_argument("--ray-address", default=None, help="--backend ray: a running Ray cluster (host:6379)")
    parser.add_argument("--slurm-partition", default=None, help="--backend submitit: the SLURM partition")
    parser.add_argument("--timeout-min", type=int, default=120, help="--backend submitit: a job's time limit")
    return parser


class Terminated(BaseException):
    """SIGTERM reached astg-eval (``kill``, a cluster's stop): it ends as Ctrl-C does, its workers with it."""


def _terminate(signum: int, frame) -> None:
    signal.signal(signum, signal.SIG_IGN)  # one stop; the workers are ended by the pool's clean-up
    raise Terminated()


def main(argv: list[str] | None = None) -> int:
    """Console entry point (``astg-eval``). Every argument is checked before torch is imported, so that
    bad input ends in one line in about a second."""
    args = build_parser().parse_args(argv)
    kept = f"the finished (method, scenario) jobs are kept in {args.out or 'the --out folder'}/jobs: run the same " \
           f"command with --resume to continue"
    main_thread = threading.current_thread() is threading.main_thread()  # where signals can be taken
    previous = signal.signal(signal.SIGTERM, _terminate) if main_thread else None
    try:
        return _main(args)
    except KeyboardInterrupt:  # the workers are stopped; what finished is in the job cache
        print(f"astg-eval: interrupted; {kept}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Terminated:
        print(f"astg-eval: stopped by SIGTERM; {kept}", file=sys.stderr)
        return 128 + signal.SIGTERM
    except BrokenProcessPool:  # a worker was killed (out of memory, a signal): no traceback per queued job
        print(f"astg-eval: a worker process died (killed, or out of memory); {kept}", file=sys.stderr)
        return 1
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


@one_line_errors("astg-eval")
def _main(args: argparse.Namespace) -> int:
    if args.episodes < 1:
        raise ConfigError(f"--episodes: must be >= 1, got {args.episodes}")
    if args.batch < 1:
        raise ConfigError(f"--batch: must be >= 1, got {args.batch}")
    if args.seed < 0:
        raise ConfigError(f"--seed: must be >= 0, got {args.seed}")
    if args.workers is None:
        args.workers = (os.cpu_count() or 1) if args.device == "cpu" else 1
    if args.workers < 1:
        raise ConfigError(f"--workers: must be >= 1, got {args.workers}")
    if args.timeout_min < 1:
        raise ConfigError(f"--timeout-min: must be >= 1, got {args.timeout_min}")
    if args.backend in ("ray", "submitit"):
        check_installed(f"--backend: {args.backend}", args.backend,
                        f'pip install -e ".[{"ray" if args.backend == "ray" else "cluster"}]"')
    if args.ray_address is not None and args.backend != "ray":
        raise ConfigError("--ray-address: only with --backend ray")
    if args.ray_address is not None:
        check_ray_address("--ray-address", args.ray_address)
    if args.slurm_partition is not None and args.backend != "submitit":
        raise ConfigError("--slurm-partition: only with --backend submitit")
    if args.render is not None and args.render < 0:
        raise ConfigError(f"--render: must be a test episode >= 0, got {args.render}")
    check_non_negative("--safety-space", args.safety_space)  # nan or a negative margin would be silently wrong
    if args.render_only and args.render is None:
        raise ConfigError("--render-only: give the episode to render with --render EPISODE")
    scenarios = select_scenarios(args.scenarios)
    base = load_env_config(args.env, parse_overrides(args.set))
    check_device("--device", args.device)
    import_plugins(tuple(args.plugins))  # the user's; a checkpoint naming others is refused in one line
    for run in args.runs:  # the files now; their contents once torch is there
        existing_file(checkpoint_file(run))
    if args.no_baselines and args.baselines is not None:
        raise ConfigError("--no-baselines: drop it or --baselines, not both")
    baselines = [] if args.no_baselines else args.baselines or ["orca", "straight"]
    for name in baselines:
        check_baseline(name, "--baselines")
    if not args.runs and not baselines:
        raise ConfigError("nothing to evaluate: give run folders or baseline names")
    render_label = None if args.render is None else select_scenarios([args.render_scenario], "--render-scenario")[0]
    out = Path(args.out or f"results/eval-{time.strftime('%Y%m%d-%H%M%S')}")
    earlier = earlier_results(out)
    if args.replace and args.resume:
        raise ConfigError("--replace: drop it or --resume, not both (--resume reuses the stored jobs --replace deletes)")
    if earlier and not (args.resume or args.replace or args.render_only):
        shown = ", ".join(earlier[:3]) + (", ..." if len(earlier) > 3 else "")
        raise ConfigError(f"--out: {out} holds an earlier evaluation ({shown}); --resume continues it, --replace "
                          f"deletes its results first, or name another --out")
    ensure_writable(str(out))  # before the evaluation, not after it (a check that leaves no trace)

    # every argument is checked: now the simulator, the networks and the checkpoints' contents
    import torch

    from astg_rl.envs.render import render_gif, render_png
    from astg_rl.eval.suite import JobBackend, baseline_method, evaluate, record_episode, trained_method

    torch.set_num_threads(1)
    quiet_torchrl()
    methods = [trained_method(run, device=args.device, query_env=args.query_env) for run in args.runs]
    methods += [baseline_method(name, args.safety_space) for name in baselines]
    names = [m.name for m in methods]
    if len(set(names)) != len(names):
        raise ConfigError(f"methods: two methods share a name in {names}; rename a run folder")
    if args.replace:
        remove_results(out, earlier)
    if not args.render_only:
        start = time.perf_counter()
        backend = None if args.backend == "local" and args.workers == 1 else JobBackend(
            args.backend, args.workers, args.ray_address, str(out / "submitit"), args.slurm_partition, args.timeout_min)
        results = evaluate(methods, base, scenarios, args.episodes, args.batch, args.seed,
                           progress=not args.no_progress, workers=args.workers,
                           cache=JobCache(out / "jobs", reuse=args.resume), backend=backend)
        write_report(out, methods, base, scenarios, results, args, time.perf_counter() - start)
    if render_label is not None:
        rollouts = {m.name: record_episode(m, base, render_label, args.render, args.seed) for m in methods}
        stem = out / f"episode{args.render}_{render_label.label.replace('+', 'p')}"
        heading = base.robot.kinematics == "unicycle"  # every method's robot is the base env's (check_world)
        render_png(rollouts, f"{stem}.png", heading=heading)  # time marks from each rollout's own Δt
        for name, rollout in ({} if args.no_gif else rollouts).items():
            render_gif(rollout, f"{stem}_{name}.gif", title=name, heading=heading)
    print(f"\nwritten to {out}/")
    return 0


def write_report(out: Path, methods, base, scenarios, results, args: argparse.Namespace, wall: float) -> None:
    """Prints the tables and writes the tables, metrics and plots into ``out``."""
    from astg_rl.eval.plots import plot_curves, plot_outcomes
    from astg_rl.eval.suite import scenario_config

    labels = [s.label for s in scenarios]
    seeds = over_seeds(results)  # "<method> (n seeds)": mean ± std over the runs <method>-s<seed>
    ours = one_row_per_method(results)
    paper = published() if args.published else {}
    shown = beside_paper(ours, paper)  # each method's "(paper)" row right under ours
    table1_labels = [s.label for s in scenarios if s.group in ("dynamic", "static")]
    table2_labels = [s.label for s in scenarios if s.group == "complex"]
    real_labels = [s.label for s in scenarios if s.group == "real"]
    worlds = {s.label: s.episodes(scenario_config(methods[0], base, s, args.seed), args.episodes) for s in scenarios}
    fewer = {label: n for label, n in worlds.items() if n != args.episodes}
    parts = [f"{len(methods)} methods × {len(scenarios)} scenarios, {args.episodes} test episodes each"
             + (" (" + ", ".join(f"{label}: {n}, all its worlds" for label, n in fewer.items()) + ")" if fewer else "")
             + f", seed {args.seed} ({wall:.0f} s)\n"]
    if table1_labels:
        parts.append("Table I layout (simple scenarios)\n\n" + grouped_table(shown, table1_labels))
    if table2_labels:
        parts.append("Table II layout (5 dynamic + 5 static)\n\n" + grouped_table(shown, table2_labels))
    if real_labels:
        parts.append("Real crowds (ETH/UCY, recorded people)\n\n" + real_table(ours, real_labels, worlds))
    parts.append("Outcomes: success / collision / timeout\n\n" + outcomes_table(ours, labels))
    print("\n\n".join(parts))

    write_json(str(out / "metrics.json"), {"episodes": args.episodes, "worlds": worlds, "seed": args.seed, "scenarios": labels,
                                           "methods": {m.name: m.source for m in methods}, "results": results,
                                           "over_seeds": seeds})
    layouts = (("table1.md", table1_labels, lambda ls: grouped_table(shown, ls)),
               ("table2.md", table2_labels, lambda ls: grouped_table(shown, ls)),
               ("real.md", real_labels, lambda ls: real_table(ours, ls, worlds)))
    for name, table_labels, layout in layouts:
        if table_labels:  # a layout none of whose scenarios ran is not written (nor left from an earlier run)
            atomic_write(str(out / name), lambda p, ls=table_labels, f=layout: Path(p).write_text(f(ls) + "\n"))
        else:
            (out / name).unlink(missing_ok=True)
    atomic_write(str(out / "outcomes.md"),
                 lambda p: Path(p).write_text(outcomes_table(ours, labels) + "\n"))
    per_scenario = {label: out / f"all_metrics_{label.replace('+', 'p')}.md" for label in labels}
    for stale in set(out.glob("all_metrics_*.md")) - set(per_scenario.values()):
        stale.unlink()  # a scenario of an earlier evaluation resumed into this folder that this one did not run
    for label in labels:
        atomic_write(str(per_scenario[label]),
                     lambda p, label=label: Path(p).write_text(
                         metrics_table({m: results[m][label] for m in results}, COLUMNS) + "\n"))
    atomic_write(str(out / "metrics.csv"), lambda p: _write_csv(p, results))
    cache = JobCache(out / "jobs")
    seconds = {name: [cache.seconds(name, label) for label in labels] for name in results}
    atomic_write(str(out / "cost.md"), lambda p: Path(p).write_text(cost_table(seconds)))
    plot_outcomes(ours, labels, str(out / "outcomes.png"))
    plot_curves(shown, str(out / "curves.png"))


RESULTS = ("metrics.json", "metrics.csv", "table1.md", "table2.md", "real.md", "outcomes.md", "cost.md",
           "outcomes.png", "curves.png", "all_metrics_*.md", "episode*.png", "episode*_*.gif", "jobs", "submitit")


def earlier_results(out: Path) -> list[str]:
    """The names in ``out`` that an evaluation writes (:data:`RESULTS`), sorted; [] for a new or unused folder."""
    if not out.is_dir():
        return []
    return sorted({path.name for pattern in RESULTS for path in out.glob(pattern)})


def remove_results(out: Path, names: list[str]) -> None:
    """Deletes an earlier evaluation's results (``names`` in ``out``, from :func:`earlier_results`);
    the folder's other files stay."""
    for name in names:
        path = out / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink(missing_ok=True)


def cost_table(seconds: dict[str, list[float | None]]) -> str:
    """Minutes of one core per method: {method: the wall seconds of each of its (method, scenario)
    jobs, None where unknown} -> markdown. A reused job counts the time of the run that made it; a
    method with a job of unknown time (stored by older code) shows "–", and the total says how many."""
    rows, total, unknown = [], 0.0, 0
    for name, times in seconds.items():
        missing = sum(t is None for t in times)
        unknown += missing
        total += sum(t for t in times if t is not None)
        rows.append(f"| {name} | {'–' if missing else f'{sum(times) / 60:.1f}'} |")
    last = f"| all | {total / 60:.1f}{f' (+ {unknown} jobs of unknown time)' if unknown else ''} |"
    return "\n".join(["| method | minutes of one core |", "|---|---|", *rows, last]) + "\n"


def _write_csv(path: str, results) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["method", "scenario", "metric", "value"])
        for method, by_label in results.items():
            for label, metrics in by_label.items():
                for key, value in metrics.items():
                    writer.writerow([method, label, key, value])


if __name__ == "__main__":
    sys.exit(main())
