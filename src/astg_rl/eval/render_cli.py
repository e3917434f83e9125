"""``astg-render``: one fixed test episode for several policies, side by side (PNG) and one GIF each.

    astg-render --env row3and2 --episode 3 --out renders/
"""

from __future__ import annotations

import argparse
import os
import sys

import torch

from astg_rl.envs.config import ConfigError, load_env_config
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.envs.render import render_gif, render_png
from astg_rl.envs.scenarios import PlacementError
from astg_rl.eval.cli import parse_overrides
from astg_rl.policies.baselines import BASELINES, make_baseline


def main(argv: list[str] | None = None) -> int:
    torch.set_num_threads(1)
    parser = argparse.ArgumentParser(prog="astg-render", description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="circle_crossing", help="shipped env config name or YAML path")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override an env key")
    parser.add_argument("--policies", nargs="+", default=["orca", "straight"], choices=sorted(BASELINES))
    parser.add_argument("--episode", type=int, default=0, help="index of the episode in its phase")
    parser.add_argument("--phase", default="test", choices=["train", "val", "test"])
    parser.add_argument("--out", default="renders", help="output folder")
    parser.add_argument("--no-gif", action="store_true", help="write the PNG only")
    args = parser.parse_args(argv)
    try:
        if args.episode < 0:
            raise ConfigError(f"--episode: must be >= 0, got {args.episode}")
        cfg = load_env_config(args.env, {**parse_overrides(args.set), "action_mode": "continuous"})
        env = CrowdNavEnv(cfg, batch_size=1, phase=args.phase)
        rollouts = {}
        for name in args.policies:
            td = env.reset(episodes=[args.episode])
            rollouts[name] = env.rollout(cfg.max_steps, make_baseline(name, cfg), auto_reset=False, tensordict=td)
    except (ConfigError, PlacementError) as err:
        print(f"astg-render: {err}", file=sys.stderr)
        return 2
    stem = os.path.join(args.out, f"{cfg.scenario}_{args.phase}{args.episode}")
    print(render_png(rollouts, f"{stem}.png", cfg.time_step))
    if not args.no_gif:
        for name, rollout in rollouts.items():
            print(render_gif(rollout, f"{stem}_{name}.gif", cfg.time_step, title=name))
    return 0


if __name__ == "__main__":
    sys.exit(main())
