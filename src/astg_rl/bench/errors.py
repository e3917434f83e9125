"""``astg-bench-errors``: how long a command takes to refuse bad input, each case a fresh process.

    astg-bench-errors                       # every case, 5 runs each, median (min–max)
    astg-bench-errors --runs 3 --json       # one JSON line per case

A refusal is checked before torch, TensorDict and TorchRL are imported (docs/DESIGN.md, "No torch
before the config is checked"); the last row times those imports alone, what every refusal used to
pay first. Times are wall seconds of the whole process, Python's start included.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time

CASES = {  # name -> (argv after the interpreter, the exit code the case must end with)
    "astg-train env.robot.radius=-0.3": (["-c", "from astg_rl.cli.train import main; main()", "env.robot.radius=-0.3"], 2),
    "astg-train model.spatial_layer=gatt": (["-c", "from astg_rl.cli.train import main; main()",
                                             "model.spatial_layer=gatt"], 2),
    "astg-train modle=astg": (["-c", "from astg_rl.cli.train import main; main()", "modle=astg"], 2),
    "astg-eval --scenarios nope": (["-c", "import sys; from astg_rl.cli.eval import main; sys.exit(main())",
                                    "--scenarios", "nope"], 2),
    "astg-eval no/such/run": (["-c", "import sys; from astg_rl.cli.eval import main; sys.exit(main())",
                               "no/such/run"], 2),
    "astg-export no/such/run": (["-c", "import sys; from astg_rl.cli.export import main; sys.exit(main())",
                                 "no/such/run", "--out", "x.onnx"], 2),
    "import torch, tensordict, torchrl (for comparison)": (["-c", "import torch, tensordict, torchrl"], 0),
}


def time_case(argv: list[str], code: int, runs: int, folder: str) -> list[float]:
    """Wall seconds of ``runs`` fresh processes of ``argv``; RuntimeError if one ends with another code."""
    seconds = []
    for _ in range(runs):
        start = time.perf_counter()
        done = subprocess.run([sys.executable, *argv], cwd=folder, capture_output=True, text=True)
        seconds.append(time.perf_counter() - start)
        if done.returncode != code:
            raise RuntimeError(f"{argv}: exit code {done.returncode}, expected {code}: {done.stderr.strip()[-300:]}")
    return seconds


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="astg-bench-errors", description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5, help="fresh processes per case (the median is shown)")
    parser.add_argument("--json", action="store_true", help="one JSON line per case")
    args = parser.parse_args(argv)
    if args.runs < 1:
        print(f"astg-bench-errors: --runs: must be >= 1, got {args.runs}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as folder:  # a refusal writes nothing; any stray file goes with it
        if not args.json:
            print("| case | median (s) | min–max (s) |\n|---|---|---|")
        for name, (case, code) in CASES.items():
            seconds = time_case(case, code, args.runs, folder)
            median, low, high = statistics.median(seconds), min(seconds), max(seconds)
            if args.json:
                print(json.dumps({"case": name, "median_s": median, "min_s": low, "max_s": high, "runs": args.runs}))
            else:
                print(f"| {name} | {median:.2f} | {low:.2f}–{high:.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
