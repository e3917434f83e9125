"""``astg-bench-env``: simulator throughput, env steps per second, one thread.

    astg-bench-env                       # B in {1, 16, 64, 256} x n in {5, 10, 15, 20}
    astg-bench-env --batch 64 --humans 5 15 --seconds 3

One env step of a batch of B worlds counts as B steps. Humans are ORCA circle crossers, the robot
takes uniformly random discrete actions, and finished worlds reset (so resets are in the figure).
20 humans do not fit the 4 m circle with the SPEC's 0.8 m clearance (placement fails in about half
of the worlds), so n = 20 runs on a 6 m circle. The reference is the CrowdNav simulator on this
machine: about 6,500 steps/s with 5 humans and 550 with 15.
"""

from __future__ import annotations

import argparse
import time

import torch

from astg_rl.cli import one_line_errors
from astg_rl.envs.crowd_nav import CrowdNavEnv


REFERENCE_STEPS_PER_S = {5: 6500.0, 15: 550.0}  # CrowdNav's simulator, same machine, one world


def circle_radius_for(n: int) -> float:
    return 4.0 if n <= 15 else 6.0


def steps_per_second(batch: int, n: int, seconds: float, seed: int = 0) -> float:
    env = CrowdNavEnv(batch_size=batch, scenario="circle_crossing", n_dynamic=n,
                      circle_radius=circle_radius_for(n), seed=seed)
    gen = torch.Generator().manual_seed(seed)
    td = env.reset()
    for _ in range(3):  # warm-up
        _, td = env.step_and_maybe_reset(td.set("action", torch.randint(0, env.cfg.action_count, (batch,), generator=gen)))
    steps, start = 0, time.perf_counter()
    while True:
        _, td = env.step_and_maybe_reset(td.set("action", torch.randint(0, env.cfg.action_count, (batch,), generator=gen)))
        steps += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds and steps >= 5:
            return steps * batch / elapsed


@one_line_errors("astg-bench-env")
def main(argv: list[str] | None = None) -> int:
    torch.set_num_threads(1)
    parser = argparse.ArgumentParser(prog="astg-bench-env", description=__doc__.split("\n\n")[0])
    parser.add_argument("--batch", type=int, nargs="+", default=[1, 16, 64, 256], help="worlds per env")
    parser.add_argument("--humans", type=int, nargs="+", default=[5, 10, 15, 20], help="dynamic humans")
    parser.add_argument("--seconds", type=float, default=2.0, help="timed seconds per cell")
    args = parser.parse_args(argv)
    results = {(b, n): steps_per_second(b, n, args.seconds) for b in args.batch for n in args.humans}
    print(f"env steps/s, one thread (torch {torch.__version__}); n = 20 on a 6 m circle\n")
    print("| B \\ n | " + " | ".join(str(n) for n in args.humans) + " |")
    print("|---|" + "---|" * len(args.humans))
    for b in args.batch:
        print(f"| {b} | " + " | ".join(f"{results[b, n]:,.0f}" for n in args.humans) + " |")
    refs = [(b, n) for b in args.batch for n in args.humans if n in REFERENCE_STEPS_PER_S]
    if refs:
        print("\nagainst the CrowdNav simulator (one world):")
        for b, n in refs:
            print(f"  B = {b:>3}, n = {n:>2}: {results[b, n] / REFERENCE_STEPS_PER_S[n]:.1f}x "
                  f"({REFERENCE_STEPS_PER_S[n]:,.0f} steps/s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
