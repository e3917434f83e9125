"""``astg-export``: a trained run as one ONNX file that acts on its own (docs/deploy.md).

    astg-export checkpoints/astg-s0 --out astg.onnx                 # best.pt of a run folder, or a .pt file
    astg-export checkpoints/sarl-s0 --out sarl.onnx --max-humans 20 --check 10000

The file holds the value network and its planner (candidate actions, the humans' one-step propagation,
the reward estimate, the argmax) and says in its metadata which checkpoint and command it came from.
Before it is put in place, ONNX Runtime runs it on ``--check`` states met by the policy in its test
worlds: it must pick the policy's action on each (ties in float rounding are counted and reported), else
nothing is written and the command exits 1. ``astg_rl.deploy.Policy(FILE).act(observation)`` runs it.
"""

from __future__ import annotations

import argparse
import shlex
import sys

from astg_rl.checkpoint import existing_file
from astg_rl.cli import one_line_errors
from astg_rl.config import ConfigError, import_plugins
from astg_rl.policies.export_format import MAX_HUMANS_LIMIT, ExportError, check_max_humans
from astg_rl.run_files import checkpoint_file

EXIT_DIFFERENT = 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="astg-export", description=__doc__.split("\n\n")[0])
    parser.add_argument("run", help="a run folder (its best.pt, else last.pt) or a checkpoint file")
    parser.add_argument("--out", required=True, help="the ONNX file to write (written atomically)")
    parser.add_argument("--max-humans", type=int, default=None,
                        help=f"the most humans one decision takes, up to {MAX_HUMANS_LIMIT} (default: the slots of "
                             f"the worlds it was trained in); fewer are padded and masked")
    parser.add_argument("--check", type=int, default=1000, metavar="STATES",
                        help="states on which the file must act as the policy before it is written (default "
                             "1000; 0: no check)")
    parser.add_argument("--dynamic-batch", action="store_true",
                        help="a file for any number of worlds at once (default: one world, about 10%% faster)")
    parser.add_argument("--plugins", nargs="+", default=[], metavar="MODULE",
                        help="modules to import first, as the run was trained with (a checkpoint never imports code)")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Console entry point (``astg-export``): the arguments and the checkpoint's path are checked before
    torch is imported."""
    args = build_parser().parse_args(argv)
    return _main(args, argv if argv is not None else sys.argv[1:])


@one_line_errors("astg-export", extra=(ExportError,))
def _main(args: argparse.Namespace, argv: list[str]) -> int:
    if args.check < 0:
        raise ConfigError(f"--check: must be >= 0, got {args.check}")
    check_max_humans(args.max_humans)  # export_onnx checks it too; here before torch
    import_plugins(tuple(args.plugins))
    existing_file(checkpoint_file(args.run))
    import torch

    from astg_rl.policies.export import export_onnx
    from astg_rl.policies.trained import load_policy

    torch.set_num_threads(1)
    policy = load_policy(args.run)
    try:
        report = export_onnx(policy, args.out, args.max_humans, command=shlex.join(["astg-export", *argv]),
                             check_states=args.check, dynamic_batch=args.dynamic_batch)
    except ExportError as err:
        if "differs from the policy's" in str(err):
            print(f"astg-export: {err}", file=sys.stderr)
            return EXIT_DIFFERENT
        raise
    meta = report.metadata
    print(f"wrote {report.path} ({report.bytes / 1e6:.1f} MB): {meta['model']} from {policy.checkpoint}, "
          f"{meta['kinematics']}, up to {meta['max_humans']} humans, reads {', '.join(meta['reads'])}")
    if report.agreement is not None:
        print(f"checked: {report.agreement.line()}")
    return 0
