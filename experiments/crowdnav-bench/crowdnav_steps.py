"""CrowdNav's own simulator, stepped for a while: prints one JSON line {"humans": n, "steps_per_s": x}.

Run with the interpreter of CrowdNav's environment (see README.md) and the CrowdNav checkout on
``--crowdnav``; it imports nothing of astg_rl. The world is CrowdNav's default (``crowd_nav/configs/
env.config``: circle crossing of radius 4, ORCA humans, invisible robot, Δt = 0.25) with
``sim.human_num = n`` and, for n > 15, ``sim.circle_radius = 6`` (astg-bench-env's rule: 20 humans do not fit
the 4 m circle). The robot takes uniformly random actions from the same 81 holonomic velocities as
astg_rl's (5 exponentially spaced speeds × 16 headings, and stop); a finished episode resets, so resets
are in the figure, as they are in ours. ``--robot orca`` has CrowdNav's ORCA robot choose instead.
"""

import argparse
import configparser
import json
import math
import os
import random
import sys
import time


def action_table(n_speeds=5, n_headings=16, v_pref=1.0):
    speeds = [(math.exp((k + 1) / n_speeds) - 1) / (math.e - 1) * v_pref for k in range(n_speeds)]
    moves = [(0.0, 0.0)]
    for h in range(n_headings):
        angle = h * 2 * math.pi / n_headings
        moves += [(math.cos(angle) * s, math.sin(angle) * s) for s in speeds]
    return moves


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--crowdnav", required=True, help="a checkout of github.com/vita-epfl/CrowdNav")
    parser.add_argument("--humans", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--robot", choices=["random", "orca"], default="random")
    args = parser.parse_args()
    sys.path.insert(0, os.path.abspath(args.crowdnav))
    from crowd_sim.envs.crowd_sim import CrowdSim
    from crowd_sim.envs.policy.orca import ORCA
    from crowd_sim.envs.utils.action import ActionXY
    from crowd_sim.envs.utils.robot import Robot

    config = configparser.RawConfigParser()
    config.read(os.path.join(args.crowdnav, "crowd_nav", "configs", "env.config"))
    config.set("sim", "human_num", str(args.humans))
    config.set("sim", "circle_radius", "4" if args.humans <= 15 else "6")
    env = CrowdSim()
    env.configure(config)
    robot = Robot(config, "robot")
    robot.set_policy(ORCA())
    robot.policy.multiagent_training = True  # else CrowdNav's train phase places one human (as for CADRL)
    env.set_robot(robot)
    moves = [ActionXY(vx, vy) for vx, vy in action_table()]
    rng = random.Random(0)

    def act(ob):
        return robot.act(ob) if args.robot == "orca" else moves[rng.randrange(len(moves))]

    ob = env.reset(phase="train")
    for _ in range(3):  # warm-up
        ob, _, done, _ = env.step(act(ob))
        if done:
            ob = env.reset(phase="train")
    steps, start = 0, time.perf_counter()
    while True:
        ob, _, done, _ = env.step(act(ob))
        if done:
            ob = env.reset(phase="train")
        steps += 1
        elapsed = time.perf_counter() - start
        if elapsed >= args.seconds and steps >= 5:
            break
    print(json.dumps({"humans": args.humans, "robot": args.robot, "steps_per_s": steps / elapsed}))


if __name__ == "__main__":
    main()
