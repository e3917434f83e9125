"""``astg-eval``: evaluate robot policies on fixed test episodes and print the SPEC §4 metrics.

    astg-eval                                   # ORCA robot and straight-to-goal, 5 dynamic humans
    astg-eval --env train_mix --episodes 500    # a shipped env config, more episodes
    astg-eval --set scenario=row3and2 --set n_dynamic=5 --policies orca
    astg-eval --json results.json               # also write the metrics as JSON (atomically)

Every method runs on the same test worlds (episode i of the test phase is one fixed world).
"""

from __future__ import annotations

import argparse
import sys
import time

import torch
import yaml

from astg_rl.envs.config import ConfigError, load_env_config
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.envs.scenarios import SCENARIOS, PlacementError
from astg_rl.eval.metrics import summarize
from astg_rl.eval.rollout import run_episodes
from astg_rl.eval.tables import metrics_table
from astg_rl.io import write_json
from astg_rl.policies.baselines import BASELINES, make_baseline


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
    parser = argparse.ArgumentParser(prog="astg-eval", description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="circle_crossing", help="shipped env config name or YAML path")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override an env key, e.g. n_dynamic=10 or robot.radius=0.4 (repeatable)")
    parser.add_argument("--policies", nargs="+", default=["orca", "straight"], choices=sorted(BASELINES))
    parser.add_argument("--episodes", type=int, default=200, help="test episodes per method")
    parser.add_argument("--batch", type=int, default=100, help="worlds stepped in parallel")
    parser.add_argument("--phase", default="test", choices=["train", "val", "test"])
    parser.add_argument("--safety-space", type=float, default=0.0, help="ORCA robot safety space (m)")
    parser.add_argument("--gamma", type=float, default=0.9, help="discount γ of the return")
    parser.add_argument("--json", default=None, help="also write the metrics to this JSON file")
    parser.add_argument("--progress", action="store_true", help="show a progress bar over episodes")
    return parser


def main(argv: list[str] | None = None) -> int:
    torch.set_num_threads(1)
    args = build_parser().parse_args(argv)
    try:
        if args.episodes < 1:
            raise ConfigError(f"--episodes: must be >= 1, got {args.episodes}")
        if args.batch < 1:
            raise ConfigError(f"--batch: must be >= 1, got {args.batch}")
        # the baselines plan continuous velocities
        cfg = load_env_config(args.env, {**parse_overrides(args.set), "action_mode": "continuous"})
        results = {}
        for name in args.policies:
            env = CrowdNavEnv(cfg, batch_size=min(args.batch, args.episodes))
            policy = make_baseline(name, cfg, safety_space=args.safety_space)
            start = time.perf_counter()
            records = run_episodes(env, policy, args.episodes, phase=args.phase, gamma=args.gamma,
                                   progress=args.progress)
            metrics = summarize(records, cfg.time_step, cfg.time_limit)
            metrics["wall_s"] = time.perf_counter() - start
            results[name] = metrics
    except (ConfigError, PlacementError) as err:
        print(f"astg-eval: {err}", file=sys.stderr)
        return 2
    n, m = SCENARIOS[cfg.scenario].counts(cfg)
    print(f"scenario {cfg.scenario}: {n} dynamic + {m} static humans, {args.episodes} {args.phase} episodes, "
          f"seed {cfg.seed}\n")
    print(metrics_table(results))
    if args.json:
        write_json(args.json, {"env": cfg.to_dict(), "episodes": args.episodes, "phase": args.phase,
                                      "results": results})
    return 0


if __name__ == "__main__":
    sys.exit(main())
