"""``astg-bench-models``: forward cost of one lookahead and of one training step, per model, one thread.

    astg-bench-models                          # every model, n in {5, 10, 15}
    astg-bench-models --models astg sarl --humans 5
    astg-bench-models --params                 # parameter counts
    astg-bench-models --compile --models astg --humans 5   # eager vs torch.compile training step
    astg-bench-models --updates --humans 5     # the real update: target per batch vs cached per target copy
    astg-bench-models --plain --humans 5       # ASTG against the plain eager formulation, same weights
    astg-bench-models --decision               # one world's decision, every shipped checkpoint, n in {5, 20, 50, 75}
    astg-bench-models --scaling --models astg  # env step, lookahead and update at n in {5, 10, 20, 50, 75}

Lookahead: 64 worlds x 81 candidate actions, propagated with the env's lookahead and scored by the
model (no grad) as the actor does it, a few worlds per call; the figure is the model's forward only,
the propagation is printed beside it.
Training step: a batch of 100 states — forward, MSE backward, a target-network forward on the 100
next states, and a (fused) Adam step. The reference is CrowdNav's SARL: 6.5 ms per training step of 100
on this machine (data loading included).
Decision: what a robot pays every control step — one world (batch 1), the lookahead actor's whole
call (the 81 candidates propagated, scored by the model, the argmax) of a shipped checkpoint
(``checkpoints/paper/<model>-s0``, ``checkpoints/zoo/<model>-s0``; a model without one: fresh
weights, marked), with the propagation alone beside it. Crowds beyond 15 walk a circle of
max(6, n/4) m (``astg-bench-env``'s worlds).
Scaling: per n, one world's env step (µs), one world's ASTG decision and one update of 100 (ms),
each with its growth exponent against the previous n (log cost ratio / log n ratio: 1 is linear).
"""

from __future__ import annotations

import argparse
import copy
import time

import torch

from astg_rl.bench.env import steps_per_second, world_config
from astg_rl.cli import one_line_errors
from astg_rl.config import COUNT_LIMIT
from astg_rl.envs.crowd_nav import CrowdNavEnv
from astg_rl.envs.dynamics import lookahead
from astg_rl.learning.algorithms import algorithm_config, make_loss
from astg_rl.learning.learner import Learner
from astg_rl.models.factory import MODELS, make_model, parameter_count
from astg_rl.models.plain import plain_astg_value
from astg_rl.policies.lookahead import LookaheadActor
from astg_rl.policies.trained import load_policy


CROWDNAV_SARL_TRAIN_STEP_MS = 6.5


def _timed(fn, repeats: int) -> float:
    fn()  # warm-up
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats * 1e3


SHIPPED = {"paper": ("astg", "astg_spatial", "astg_temporal", "rgl", "sarl", "sgdqn"),
           "zoo": ("cadrl", "lstm_rl", "om_sarl")}  # checkpoints/<folder>/<model>-s0
DECISION_HUMANS = [5, 20, 50, 75]
SCALING_HUMANS = [5, 10, 20, 50, 75]


def _states(n: int, batch: int, seed: int = 0):
    """Observations [batch] of n-human crossings a few steps in, and their next states."""
    env = CrowdNavEnv(batch_size=batch, **world_config(n, seed))
    td = env.reset()
    gen = torch.Generator().manual_seed(seed)
    for _ in range(3):
        td = env.step(td.set("action", torch.randint(0, env.cfg.action_count, (batch,), generator=gen))).get("next")
    nxt = env.step(td.clone().set("action", torch.randint(0, env.cfg.action_count, (batch,), generator=gen))).get("next")
    return env, td, nxt


def bench_lookahead(name: str, n: int, repeats: int) -> tuple[float, float]:
    """(the model's forward on 64 worlds x 81 candidates as the actor runs it — a few worlds per call —,
    the propagation) in ms."""
    env, td, _ = _states(n, 64)
    model = make_model(name)
    actor = LookaheadActor.for_env(model, env, 0.9)
    key = "action_value" if name == "sgdqn" else "state_value"
    propagate_ms = _timed(lambda: lookahead(td, env.actions, env.cfg), repeats)
    candidates = lookahead(td, env.actions, env.cfg)
    with torch.no_grad():
        forward_ms = _timed(lambda: actor.chunked_values(candidates, key), repeats)
    return forward_ms, propagate_ms


def shipped_checkpoint(name: str):
    """checkpoints/<paper|zoo>/<name>-s0 when it is there (from the repository's root), else None."""
    from pathlib import Path

    for folder, names in SHIPPED.items():
        path = Path("checkpoints") / folder / f"{name}-s0"
        if name in names and (path / "best.pt").is_file():
            return path
    return None


def bench_decision(name: str, n: int, repeats: int) -> tuple[float, float, bool]:
    """(one world's whole decision, its propagation alone) in ms, and whether a shipped checkpoint
    decided (else fresh weights of the model's default config)."""
    env, td, _ = _states(n, 1)
    path = shipped_checkpoint(name)
    actor = load_policy(path).actor(env) if path else LookaheadActor.for_env(make_model(name), env, 0.9)
    with torch.no_grad():
        decision_ms = _timed(lambda: actor(td.clone(False)), repeats)
        propagate_ms = _timed(lambda: lookahead(td, env.actions, env.cfg), repeats)
    return decision_ms, propagate_ms, path is not None


def growth(costs: list[float], humans: list[int]) -> list[str]:
    """The growth exponent of each cost against the previous crowd size: log(c2/c1) / log(n2/n1)."""
    import math

    return ["—"] + [f"{math.log(c2 / c1) / math.log(n2 / n1):.2f}"
                    for c1, c2, n1, n2 in zip(costs, costs[1:], humans, humans[1:])]


class _OneBatch:
    """A replay buffer whose every sample is the same batch (the benchmarks time the update alone)."""

    def __init__(self, batch):
        self.batch = batch

    def sample(self):
        return self.batch


def _learner_step_ms(name: str, model, batch, repeats: int, cached: bool = False) -> float:
    """One update of the trainer's own Learner (the real loss, fused Adam, schedule) on ``batch``, ms;
    ``cached``: the batch carries the target's output at s' as the trainer's buffer does."""
    alg = algorithm_config({"name": "double_dqn" if name == "sgdqn" else "deep_v", "updates_per_episode": 1,
                            "target_update_episodes": COUNT_LIMIT})  # never, within a bench
    loss = make_loss(alg, model, 0.97)
    learner = Learner(alg, loss, CrowdNavEnv(batch_size=1))
    if cached:
        learner.annotate(batch)
    counters = {"updates": 0, "episodes": 0}
    return _timed(lambda: learner.learn(_OneBatch(batch), 1, counters), repeats)


def _update_batch(n: int):
    """100 transitions of an n-human crossing a few steps in, as the replay buffer stores them."""
    _, td, nxt = _states(n, 100)
    batch = td.clone()
    batch.set("next", nxt.clone())
    batch.set(("next", "reward"), torch.zeros(100, 1))
    batch.set(("next", "terminated"), torch.zeros(100, 1, dtype=torch.bool))
    batch.set("action", torch.zeros(100, dtype=torch.int64))
    return batch


def bench_update(name: str, n: int, repeats: int, cached: bool) -> float:
    """One update of the real loss (Deep V, or double DQN for SG-DQN) on a batch of 100 transitions:
    the target network's output at s' computed on the batch, or taken from the buffer's cache."""
    return _learner_step_ms(name, make_model(name), _update_batch(n), repeats, cached)


# what plain_astg_value takes, in order
PLAIN_INPUTS = [("robot", "state"), ("humans", "state"), ("humans", "history"), ("humans", "mask")]


def bench_against_plain(n: int, repeats: int) -> dict[str, float]:
    """ASTG against the plain eager formulation with the same weights (models/plain.py): the lookahead
    forward (64 worlds x 81 candidates, no grad) and one update of 100 (the plain step computes its
    target on the batch, as the project did before its targets were cached)."""
    env, td, nxt = _states(n, 64)
    model = make_model("astg")
    candidates = lookahead(td, env.actions, env.cfg)
    raw = [candidates.get(k) for k in PLAIN_INPUTS]
    actor = LookaheadActor.for_env(model, env, 0.9)
    with torch.no_grad():
        ours_look = _timed(lambda: actor.chunked_values(candidates, "state_value"), repeats)
        plain_look = _timed(lambda: plain_astg_value(model, *raw), repeats)
    return {"lookahead": ours_look, "plain_lookahead": plain_look, "plain_update": plain_update_ms(n, repeats),
            "update": bench_update("astg", n, repeats, cached=False),
            "cached_update": bench_update("astg", n, repeats, cached=True)}


def plain_update_ms(n: int, repeats: int) -> float:
    """One plain eager ASTG update of 100 transitions (target network on the batch, MSE, Adam), ms."""
    _, td, nxt = _states(n, 100)
    model = make_model("astg")
    target = copy.deepcopy(model).requires_grad_(False)
    optim = torch.optim.Adam(model.parameters(), lr=1e-3, fused=True)
    now, then = [td.get(k) for k in PLAIN_INPUTS], [nxt.get(k) for k in PLAIN_INPUTS]
    reward = torch.zeros(100, 1)

    def plain_step():
        with torch.no_grad():
            y = reward + 0.97 * plain_astg_value(target, *then)
        loss = torch.nn.functional.mse_loss(plain_astg_value(model, *now), y)
        optim.zero_grad()
        loss.backward()
        optim.step()

    return _timed(plain_step, repeats)


def bench_train_step(name: str, n: int, repeats: int, compile: bool = False) -> float:
    """One update of the trainer's Learner with the target computed on the batch, the value network
    eager or ``torch.compile``-d as ``compile=true`` makes it in the trainer, ms."""
    model = make_model(name)
    if compile:
        model = torch.compile(model)
    return _learner_step_ms(name, model, _update_batch(n), repeats)


@one_line_errors("astg-bench-models")
def main(argv: list[str] | None = None) -> int:
    torch.set_num_threads(1)
    parser = argparse.ArgumentParser(prog="astg-bench-models", description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", nargs="+", default=None, choices=sorted(MODELS),
                        help="default: every model (--decision, --scaling: every shipped one)")
    parser.add_argument("--humans", type=int, nargs="+", default=None,
                        help="crowd sizes (default 5 10 15; --decision 5 20 50 75; --scaling 5 10 20 50 75)")
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--params", action="store_true", help="print the parameter counts only")
    parser.add_argument("--plain", action="store_true",
                        help="ASTG's lookahead and update against the plain eager formulation (models/plain.py)")
    parser.add_argument("--updates", action="store_true",
                        help="time the real loss's update with the target computed per batch vs cached")
    parser.add_argument("--compile", action="store_true",
                        help="time the training step only, eager against torch.compile (slow to start)")
    parser.add_argument("--decision", action="store_true",
                        help="one world's decision (batch 1) of every shipped checkpoint; --humans default 5 20 50 75")
    parser.add_argument("--scaling", action="store_true",
                        help="env step, decision and update against the crowd size; --humans default 5 10 20 50 75")
    args = parser.parse_args(argv)
    if args.decision or args.scaling:
        humans = args.humans or (DECISION_HUMANS if args.decision else SCALING_HUMANS)
        models = args.models or sorted(set(MODELS) & {*SHIPPED["paper"], *SHIPPED["zoo"]})
        return print_decisions(models, humans, args.repeats) if args.decision else print_scaling(models, humans, args.repeats)
    args.models, args.humans = args.models or sorted(MODELS), args.humans or [5, 10, 15]
    if args.params:
        print("| model | parameters |\n|---|---|")
        for name in args.models:
            print(f"| {name} | {parameter_count(make_model(name)):,} |")
        return 0
    if args.plain:
        print("ASTG against the plain eager formulation (same weights), one thread, ms\n")
        print("| n | lookahead | plain lookahead | ratio | update (target per batch) | update (cached target) | "
              "plain update | cached / plain |\n|---|---|---|---|---|---|---|---|")
        for n in args.humans:
            r = bench_against_plain(n, args.repeats)
            print(f"| {n} | {r['lookahead']:.1f} | {r['plain_lookahead']:.1f} | "
                  f"{r['lookahead'] / r['plain_lookahead']:.2f} | {r['update']:.1f} | {r['cached_update']:.1f} | "
                  f"{r['plain_update']:.1f} | {r['cached_update'] / r['plain_update']:.2f} |", flush=True)
        return 0
    if args.updates:
        print("| model | n | update, target on the batch (ms) | update, cached target (ms) | ratio |\n|---|---|---|---|---|")
        for name in args.models:
            for n in args.humans:
                per_batch = bench_update(name, n, args.repeats, cached=False)
                cached = bench_update(name, n, args.repeats, cached=True)
                print(f"| {name} | {n} | {per_batch:.1f} | {cached:.1f} | {cached / per_batch:.2f} |", flush=True)
        return 0
    if args.compile:
        print("| model | n | train step eager (ms) | train step compiled (ms) |\n|---|---|---|---|")
        for name in args.models:
            for n in args.humans:
                eager = bench_train_step(name, n, args.repeats)
                compiled = bench_train_step(name, n, args.repeats, compile=True)
                print(f"| {name} | {n} | {eager:.1f} | {compiled:.1f} |")
        return 0
    print(f"one thread, torch {torch.__version__}; ms per call\n")
    head = " | ".join(f"lookahead n={n}" for n in args.humans) + " | " + " | ".join(f"train n={n}" for n in args.humans)
    print(f"| model | {head} |")
    print("|---|" + "---|" * (2 * len(args.humans)))
    propagate = {}
    train = {}
    for name in args.models:
        cells = []
        for n in args.humans:
            forward_ms, propagate[n] = bench_lookahead(name, n, args.repeats)
            cells.append(f"{forward_ms:.1f}")
        for n in args.humans:
            train[name, n] = bench_train_step(name, n, args.repeats)
            cells.append(f"{train[name, n]:.1f}")
        print(f"| {name} | " + " | ".join(cells) + " |")
    print("\nlookahead propagation (64 x 81, shared by every model): "
          + ", ".join(f"n={n}: {propagate[n]:.1f} ms" for n in args.humans))
    n0 = args.humans[0]
    if ("sarl", n0) in train:
        print(f"SARL training step at n={n0}: {train['sarl', n0]:.1f} ms vs CrowdNav's "
              f"{CROWDNAV_SARL_TRAIN_STEP_MS} ms ({CROWDNAV_SARL_TRAIN_STEP_MS / train['sarl', n0]:.1f}x faster)")
        if ("astg", n0) in train:
            print(f"ASTG / SARL training step at n={n0}: {train['astg', n0] / train['sarl', n0]:.2f}x")
    return 0


def print_decisions(models: list[str], humans: list[int], repeats: int) -> int:
    print(f"one world's decision (batch 1, 81 candidates), one thread, torch {torch.__version__}; ms: "
          "the whole call (the propagation alone)\n")
    print("| model | " + " | ".join(f"n = {n}" for n in humans) + " |\n|---|" + "---|" * len(humans))
    for name in models:
        cells, shipped = [], True
        for n in humans:
            decision, propagate, shipped = bench_decision(name, n, repeats)
            cells.append(f"{decision:.2f} ({propagate:.2f})")
        print(f"| {name}{'' if shipped else ' (fresh weights)'} | " + " | ".join(cells) + " |", flush=True)
    return 0


def print_scaling(models: list[str], humans: list[int], repeats: int) -> int:
    print(f"cost against the crowd size, one thread, torch {torch.__version__}; growth: the exponent against "
          "the previous n (1 linear, 2 quadratic)\n")
    env_us = [1e6 / steps_per_second(1, n, 1.0, view="step") for n in humans]
    print("| n | " + " | ".join(str(n) for n in humans) + " |\n|---|" + "---|" * len(humans))
    print("| env step, one world (µs) | " + " | ".join(f"{c:.0f}" for c in env_us) + " |")
    print("| growth | " + " | ".join(growth(env_us, humans)) + " |", flush=True)
    for name in models:
        decision = [bench_decision(name, n, repeats)[0] for n in humans]
        print(f"| {name} decision, one world (ms) | " + " | ".join(f"{c:.2f}" for c in decision) + " |")
        print("| growth | " + " | ".join(growth(decision, humans)) + " |", flush=True)
        update = [bench_update(name, n, max(3, repeats // 4), cached=True) for n in humans]
        print(f"| {name} update of 100 (ms) | " + " | ".join(f"{c:.1f}" for c in update) + " |")
        print("| growth | " + " | ".join(growth(update, humans)) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
