"""Side by side: CrowdNav's own simulator and astg-rl's, one world, one thread each, the same humans.

    python experiments/crowdnav-bench/bench.py --crowdnav PATH --crowdnav-python PY [--humans 5 10 20]

Every cell runs in a child process of its own with one thread (OMP/MKL threads and
``torch.set_num_threads(1)``), the cells of one round one after the other, for ``--rounds`` rounds;
a figure is the median over the rounds, a ratio the median of each round's ratio (the two sides of a
ratio ran seconds apart). Prints steps/s and the ratios ours/CrowdNav as a Markdown table. ``run.sh``
installs CrowdNav's environment and calls this.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
OURS = [("EnvBase, step_and_maybe_reset", "collector", 1), ("EnvBase, step + reset", "step", 1),
        ("Gymnasium", "gym", 1), ("batched, B = 64", "collector", 64),
        ("TorchRL's floor: step_and_maybe_reset, no arithmetic", "torchrl-floor", 1)]


def one_thread_env() -> dict:
    return {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def run_json(cmd: list[str]) -> dict:
    out = subprocess.run(cmd, env=one_thread_env(), capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"bench: {' '.join(cmd[:3])} ... failed:\n{out.stderr.strip()[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def crowdnav_cell(args, n: int) -> float:
    return run_json([args.crowdnav_python, str(HERE / "crowdnav_steps.py"), "--crowdnav", args.crowdnav,
                     "--humans", str(n), "--seconds", str(args.seconds)])["steps_per_s"]


def ours_cell(args, n: int, view: str, batch: int) -> float:
    return run_json([sys.executable, "-m", "astg_rl.bench.env", "--view", view, "--batch", str(batch),
                     "--humans", str(n), "--seconds", str(args.seconds), "--json"])["steps_per_s"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--crowdnav", required=True, help="a checkout of github.com/vita-epfl/CrowdNav")
    parser.add_argument("--crowdnav-python", required=True, help="the interpreter of CrowdNav's environment")
    parser.add_argument("--humans", type=int, nargs="+", default=[5, 10, 20])
    parser.add_argument("--seconds", type=float, default=3.0, help="timed seconds per cell")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    if not (Path(args.crowdnav) / "crowd_sim" / "envs" / "crowd_sim.py").is_file():
        raise SystemExit(f"bench: --crowdnav {args.crowdnav!r} is not a CrowdNav checkout (no crowd_sim/envs/crowd_sim.py)")
    figures: dict[tuple, list[float]] = {}
    ratios: dict[tuple, list[float]] = {}
    for round_ in range(args.rounds):
        for n in args.humans:
            theirs = crowdnav_cell(args, n)
            figures.setdefault(("crowdnav", n), []).append(theirs)
            for name, view, batch in OURS:
                ours = ours_cell(args, n, view, batch)
                figures.setdefault((name, n), []).append(ours)
                ratios.setdefault((name, n), []).append(ours / theirs)
            print(f"round {round_ + 1}/{args.rounds}, {n} humans: CrowdNav {theirs:,.0f} steps/s", file=sys.stderr, flush=True)
    median = statistics.median
    print(f"steps/s, one world unless batched, one thread, median of {args.rounds} rounds of {args.seconds:g} s "
          f"(ratio: ours / CrowdNav, median of the rounds' ratios)\n")
    print("| humans | CrowdNav | " + " | ".join(f"{name} | ratio" for name, _, _ in OURS) + " |")
    print("|---|---|" + "---|---|" * len(OURS))
    for n in args.humans:
        cells = [f"{median(figures[name, n]):,.0f} | {median(ratios[name, n]):.2f}×" for name, _, _ in OURS]
        print(f"| {n} | {median(figures['crowdnav', n]):,.0f} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
