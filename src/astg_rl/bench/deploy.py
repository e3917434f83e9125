"""``astg-bench-deploy``: one world's decision, PyTorch eager against the exported file on ONNX Runtime.

    astg-bench-deploy                                  # every shipped checkpoint, n in {5, 20, 75}
    astg-bench-deploy --models astg sarl --humans 5 --repeats 500

Each shipped checkpoint (checkpoints/paper, checkpoints/zoo) is exported once per crowd size n with
``--max-humans n`` (what a robot among n people would run) into a temporary folder. The world is n ORCA
circle crossers a few steps in (the model bench's). One thread everywhere. Per cell: decisions per second
and the ms of one, for the eager lookahead actor of ``astg-eval``, ONNX Runtime's session alone, and
:meth:`astg_rl.deploy.Policy.decide` (the session with the observation's checks and padding).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import torch

from astg_rl.bench.models import SHIPPED, _states, _timed, shipped_checkpoint
from astg_rl.policies.export import INPUTS, export_onnx, input_key
from astg_rl.policies.trained import load_policy

HUMANS = [5, 20, 75]


def bench_cell(name: str, n: int, repeats: int, folder: Path) -> dict[str, float]:
    """ms of one decision at n humans: eager actor, ONNX Runtime session, deploy.Policy."""
    from astg_rl.deploy import Policy

    policy = load_policy(shipped_checkpoint(name))
    env, td, _ = _states(n, 1)
    actor = policy.actor(env)
    out = folder / f"{name}-{n}.onnx"
    export_onnx(policy, out, max_humans=n)
    runtime = Policy(out)
    observation = {key: td.get(input_key(key))[0].numpy() for key in INPUTS}
    feeds = runtime.feeds(observation)
    with torch.no_grad():
        eager = _timed(lambda: actor(td.clone(False)), repeats)
    session = _timed(lambda: runtime.session.run(None, feeds), repeats)
    decide = _timed(lambda: runtime.decide(observation), repeats)
    with torch.no_grad():
        same = int(actor(td.clone(False)).get("action")[0]) == runtime.decide(observation).index
    return {"eager": eager, "session": session, "decide": decide, "same": same}


def main(argv: list[str] | None = None) -> int:
    torch.set_num_threads(1)
    names = [m for folder in SHIPPED.values() for m in folder]
    parser = argparse.ArgumentParser(prog="astg-bench-deploy", description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", nargs="+", default=names, choices=names, help="default: every shipped checkpoint")
    parser.add_argument("--humans", type=int, nargs="+", default=HUMANS, help="crowd sizes (default 5 20 75)")
    parser.add_argument("--repeats", type=int, default=200, help="decisions timed per cell")
    args = parser.parse_args(argv)
    import onnxruntime

    print(f"one world's decision, one thread, torch {torch.__version__}, onnxruntime {onnxruntime.__version__}; "
          f"decisions/s (ms): eager actor | ONNX Runtime session | deploy.Policy.decide\n")
    print("| model | " + " | ".join(f"n = {n}: eager · ORT · Policy" for n in args.humans) + " |\n|---|"
          + "---|" * len(args.humans))
    with tempfile.TemporaryDirectory() as folder:
        for name in args.models:
            if shipped_checkpoint(name) is None:
                print(f"| {name} | no shipped checkpoint (run from the repository's root) |")
                continue
            cells = []
            for n in args.humans:
                cell = bench_cell(name, n, args.repeats, Path(folder))
                cells.append(" · ".join(f"{1e3 / cell[k]:,.0f} ({cell[k]:.2f})" for k in ("eager", "session", "decide"))
                             + ("" if cell["same"] else " (another action)"))
            print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
