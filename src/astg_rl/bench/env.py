"""``astg-bench-env``: simulator throughput, env steps per second, one thread.

    astg-bench-env                                  # B in {1, 16, 64, 256} x n in {5, 10, 15, 20}
    astg-bench-env --batch 64 --humans 5 15 --seconds 3
    astg-bench-env --view gym --humans 5 20         # the Gymnasium view (one world)
    astg-bench-env --view step --batch 1 --json     # env.step and a reset when done, one JSON line per cell

One env step of a batch of B worlds counts as B steps. Humans are ORCA circle crossers, the robot
takes uniformly random discrete actions, and finished worlds reset (so resets are in the figure).
Views: ``collector`` steps through ``step_and_maybe_reset`` (what TorchRL's collectors and
``rollout`` call), ``step`` through ``env.step`` with a reset when the episode ends (a user's own
loop), ``gym`` through ``gymnasium.make("astg_rl/CrowdNav-v0")``, ``arrays`` through
:meth:`CrowdNavEnv.step_arrays` alone (the simulation without TorchRL or Gymnasium around it), and
``torchrl-floor`` through ``step_and_maybe_reset`` of an env whose step replays one stored step (no
arithmetic: what TorchRL costs around a step of this state layout). 20
humans do not fit the 4 m circle with the SPEC's 0.8 m clearance (placement fails in about half of
the worlds), so n > 15 runs on a circle of max(6, n/4) m. Side by side with CrowdNav's own simulator: ``experiments/crowdnav-bench``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch

from astg_rl.cli import one_line_errors
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.tdutils import nested_tensordict

VIEWS = ("collector", "step", "gym", "arrays", "torchrl-floor")


def circle_radius_for(n: int) -> float:
    """The crossing circle of n humans: the SPEC's 4 m up to 15, then max(6, n/4) m (placement
    fails in about half of the 20-human worlds on 4 m)."""
    return 4.0 if n <= 15 else max(6.0, n / 4)


def world_config(n: int, seed: int = 0) -> dict:
    """The bench's world: n ORCA circle crossers (on a 6 m circle beyond 15)."""
    return dict(scenario="circle_crossing", n_dynamic=n, circle_radius=circle_radius_for(n), seed=seed)


def _timed(step, seconds: float, per_step: int) -> float:
    """Steps/s of ``step()`` after 3 warm-up calls, timed for at least ``seconds`` and 5 calls."""
    for _ in range(3):
        step()
    steps, start = 0, time.perf_counter()
    while True:
        step()
        steps += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds and steps >= 5:
            return steps * per_step / elapsed


class _StoredStep(CrowdNavEnv):
    """A CrowdNavEnv whose every step returns one stored step's output (built afresh each call, as a
    step builds it): what TorchRL's machinery costs around a step, with no arithmetic."""

    def _step(self, tensordict):
        return nested_tensordict(self.stored, self.batch_size, self.device)


def steps_per_second(batch: int, n: int, seconds: float, seed: int = 0, view: str = "collector") -> float:
    """Env steps per second of ``batch`` worlds of ``n`` humans through ``view`` (see the module's docstring)."""
    if view == "gym":
        if batch != 1:
            raise ValueError("the gym view is one world: --batch 1")
        import gymnasium

        import astg_rl  # noqa: F401  (registers the Gymnasium id)

        env = gymnasium.make("astg_rl/CrowdNav-v0", **world_config(n, seed))
        rng = np.random.default_rng(seed)
        env.reset(seed=seed)

        def gym_step():
            _, _, terminated, truncated, _ = env.step(int(rng.integers(81)))
            if terminated or truncated:
                env.reset()

        return _timed(gym_step, seconds, 1)
    env = (_StoredStep if view == "torchrl-floor" else CrowdNavEnv)(batch_size=batch, **world_config(n, seed))
    gen = torch.Generator().manual_seed(seed)
    td = env.reset()
    if view == "torchrl-floor":  # the step after the reset (not done), stored
        out = CrowdNavEnv._step(env, td.clone().set("action", torch.zeros(batch, dtype=torch.int64)))
        env.stored = {key: out.get(key) for key in out.keys(True, True)}
    if view == "arrays":
        state = {key: td.get(key).numpy() for key in env.world_state_keys}

        def arrays_step():
            nonlocal state
            out = env.step_arrays(state, torch.randint(0, env.cfg.action_count, (batch,), generator=gen).numpy())
            state = {**state, **out}
            if out["done"].any():  # the finished worlds reset, through the env's own reset
                now = nested_tensordict({key: torch.from_numpy(state[key]) for key in env.world_state_keys},
                                        env.batch_size, env.device)
                now = env.reset(now.set("_reset", torch.from_numpy(out["done"])))
                state = {key: now.get(key).numpy() for key in env.world_state_keys}

        return _timed(arrays_step, seconds, batch)

    def action() -> torch.Tensor:
        return torch.randint(0, env.cfg.action_count, (batch,), generator=gen)

    def collector_step():
        nonlocal td
        _, td = env.step_and_maybe_reset(td.set("action", action()))

    def plain_step():
        nonlocal td
        td = env.step(td.set("action", action())).get("next")
        if td.get("done").any():
            td = env.reset(td.set("_reset", td.get("done")))

    return _timed(plain_step if view == "step" else collector_step, seconds, batch)


@one_line_errors("astg-bench-env")
def main(argv: list[str] | None = None) -> int:
    torch.set_num_threads(1)
    parser = argparse.ArgumentParser(prog="astg-bench-env", description=__doc__.split("\n\n")[0])
    parser.add_argument("--batch", type=int, nargs="+", default=None, help="worlds per env (gym: 1)")
    parser.add_argument("--humans", type=int, nargs="+", default=[5, 10, 15, 20], help="dynamic humans")
    parser.add_argument("--seconds", type=float, default=2.0, help="timed seconds per cell")
    parser.add_argument("--view", choices=VIEWS, default="collector", help="how the worlds are stepped")
    parser.add_argument("--json", action="store_true", help="one JSON line per cell instead of the table")
    args = parser.parse_args(argv)
    batches = args.batch or ([1] if args.view == "gym" else [1, 16, 64, 256])
    if args.view == "gym" and batches != [1]:
        parser.error("--view gym steps one world: --batch 1")
    results = {(b, n): steps_per_second(b, n, args.seconds, view=args.view) for b in batches for n in args.humans}
    if args.json:
        for (b, n), value in results.items():
            print(json.dumps({"view": args.view, "batch": b, "humans": n, "steps_per_s": value}))
        return 0
    print(f"env steps/s through {args.view}, one thread (torch {torch.__version__}); n > 15 on a 6 m circle\n")
    print("| B \\ n | " + " | ".join(str(n) for n in args.humans) + " |")
    print("|---|" + "---|" * len(args.humans))
    for b in batches:
        print(f"| {b} | " + " | ".join(f"{results[b, n]:,.0f}" for n in args.humans) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
