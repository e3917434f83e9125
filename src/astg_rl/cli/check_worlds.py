"""``astg-check-worlds``: places every world the paper's suite and training can ask for, and says how.

    astg-check-worlds                                   # suite: 9 scenarios x 1000 test episodes, seeds 0-9;
                                                        # training world, seeds 0-2: 25 000 train, 5000
                                                        # imitation, 1000 validation, 1000 test episodes
    astg-check-worlds --seeds 0 --episodes 200 --train-episodes 0
    astg-check-worlds --recordings                      # the ETH/UCY files: people, crowd, walking speeds

For every (scenario, seed) it reports how many worlds needed more than one whole-world draw (a human
that could not be placed makes the world be drawn again from the episode's own stream) and the most
draws any world took; a world that cannot be placed at all is listed and the command exits with 1.
With ``--recordings`` it reads every ETH/UCY file of the scenes instead (``$ASTG_RL_ETH_UCY``, or
``--data``) and says how many people each holds, the most at once, and how fast they walk at
``--seconds-per-frame`` (the env's ``recording.seconds_per_frame``).
"""

from __future__ import annotations

import argparse
import sys
import time

from astg_rl.cli import one_line_errors
from astg_rl.config import ConfigError, check_positive
from astg_rl.envs.config import EnvConfig, load_env_config
from astg_rl.envs.recordings import data_folder, read_recording, speed_summary
from astg_rl.envs.replay import SCENES
from astg_rl.envs.scenarios import PlacementError, draw_world
from astg_rl.eval.columns import PAPER_SUITE


def scan(cfg: EnvConfig, phase: str, episodes: int) -> dict:
    """Draws episodes 0..episodes−1 of ``phase``: {"redrawn", "max_draws", "failed": [episode, ...]}."""
    redrawn, most, failed = 0, 1, []
    for episode in range(episodes):
        try:
            draws = draw_world(cfg, phase, episode)[1]
        except PlacementError:
            failed.append(episode)
            continue
        redrawn += draws > 1
        most = max(most, draws)
    return {"redrawn": redrawn, "max_draws": most, "failed": failed}


def recordings_table(folder: str | None, seconds_per_frame: float) -> str:
    """One markdown row per recording file of :data:`~astg_rl.envs.replay.SCENES`: its scene, people,
    the most at once (on the env's 0.25 s clock), and their walking speeds (:func:`speed_summary`)."""
    root = data_folder(folder)
    lines = ["| file | scene | people | most at once | speed (m/s) mean / median / 90th pct | above 1.5 m/s |",
             "|---|---|---|---|---|---|"]
    for scene, files in SCENES.items():
        for name in files:
            recording = read_recording(str(root / name), seconds_per_frame)
            v = speed_summary(recording)
            lines.append(f"| {name} | {scene} | {len(recording.tracks)} | {recording.most_at_once(0.25)} | "
                         f"{v['mean']:.2f} / {v['median']:.2f} / {v['p90']:.2f} | {v['above_1.5']:.0%} |")
    return "\n".join(lines)


@one_line_errors("astg-check-worlds")
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="astg-check-worlds", description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(10)), help="suite seeds")
    parser.add_argument("--episodes", type=int, default=1000, help="test episodes per suite scenario and seed")
    parser.add_argument("--env", default="train_mix", help="base env (the suite's and the training world)")
    parser.add_argument("--train-seeds", type=int, nargs="+", default=[0, 1, 2], help="training seeds")
    parser.add_argument("--train-episodes", type=int, default=25_000,
                        help="train episodes of the training world (a round can use up to twice the episodes it "
                             "finishes: 10 000 RL episodes ask for at most ~20 000 + env_batch worlds)")
    parser.add_argument("--imitation-episodes", type=int, default=5000, help="imitation episodes of the training world")
    parser.add_argument("--val-episodes", type=int, default=1000, help="validation episodes of the training world")
    parser.add_argument("--test-episodes", type=int, default=1000, help="test episodes of the training world")
    parser.add_argument("--recordings", action="store_true",
                        help="the ETH/UCY recordings instead: people, the most at once, walking speeds")
    parser.add_argument("--data", default=None, help="--recordings: their folder (default $ASTG_RL_ETH_UCY)")
    parser.add_argument("--seconds-per-frame", type=float, default=EnvConfig().recording.seconds_per_frame,
                        help="--recordings: seconds between two frame numbers (the env's recording.seconds_per_frame)")
    args = parser.parse_args(argv)
    if args.recordings:
        check_positive("--seconds-per-frame", args.seconds_per_frame)
        print(f"at {args.seconds_per_frame:g} s per frame:\n\n{recordings_table(args.data, args.seconds_per_frame)}")
        return 0
    for key in ("episodes", "train_episodes", "imitation_episodes", "val_episodes", "test_episodes"):
        if getattr(args, key) < 0:
            raise ConfigError(f"--{key.replace('_', '-')}: must be >= 0, got {getattr(args, key)}")
    base = load_env_config(args.env)
    jobs = []  # (label, config, phase, episodes)
    for scenario in PAPER_SUITE:
        for seed in args.seeds:
            cfg = EnvConfig.from_dict({**base.to_dict(), "scenario": scenario.scenario, "seed": seed,
                                       "n_dynamic": scenario.n_dynamic, "n_static": scenario.n_static})
            jobs.append((f"suite {scenario.label}", cfg, "test", args.episodes, seed))
    for seed in args.train_seeds:
        cfg = EnvConfig.from_dict({**base.to_dict(), "seed": seed})
        for phase, n in (("train", args.train_episodes), ("imitation", args.imitation_episodes),
                         ("val", args.val_episodes), ("test", args.test_episodes)):
            jobs.append((f"{args.env} {phase}", cfg, phase, n, seed))

    print("| worlds | seed | phase | episodes | redrawn | most draws | unplaceable |\n|---|---|---|---|---|---|---|")
    start, failures = time.perf_counter(), 0
    for label, cfg, phase, n, seed in jobs:
        if n == 0:
            continue
        result = scan(cfg, phase, n)
        failures += len(result["failed"])
        print(f"| {label} | {seed} | {phase} | {n} | {result['redrawn']} | {result['max_draws']} | "
              f"{result['failed'] if result['failed'] else 0} |", flush=True)
    print(f"\n{sum(j[3] for j in jobs)} worlds in {time.perf_counter() - start:.0f} s; "
          f"{failures} could not be placed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
