"""``astg-bench-train``: wall time of training, per 100 episodes, and the full SPEC protocol extrapolated.

    astg-bench-train                                  # SARL and ASTG, 100 IL + 100 RL episodes each
    astg-bench-train --models astg --episodes 200 --env-batch 32

Each model runs the real trainer (``astg-train``) for a short run with the SPEC's per-episode work
(100 updates of 100 per RL episode), in a temporary folder, one thread. Reported: imitation
collection and fitting, RL collection and updates, each per 100 episodes, and the extrapolated time
of IL 3000 episodes × 50 epochs + RL 10 000 episodes. The reference: CrowdNav's SARL needs about
9 hours for that protocol on this machine (7.4 h of it collecting at 15 lookahead steps/s).
"""

from __future__ import annotations

import argparse
import csv
import tempfile
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

from astg_rl.cli import one_line_errors
from astg_rl.bench.models import plain_update_ms
from astg_rl.config import CONFIG_DIR
from astg_rl.learning.train import train
from astg_rl.models.factory import MODELS
from astg_rl.run_files import LOG


CROWDNAV_SARL_PROTOCOL_H = 9.0


def run_one(model: str, episodes: int, env_batch: int, seed: int) -> dict[str, float]:

    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / model
        overrides = [f"model={model}", f"run_dir={run_dir}", f"env_batch={env_batch}", f"seed={seed}",
                     "progress=false", "eval.episodes=0", f"algorithm.il_episodes={episodes}",
                     "algorithm.il_epochs=1", f"algorithm.rl_episodes={episodes}",
                     f"algorithm.val_every_episodes={10 * episodes}", f"checkpoint_every_episodes={10 * episodes}"]
        with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
            cfg = compose("train", overrides=overrides)
        summary = train(cfg, run_dir)
        with open(run_dir / LOG) as f:
            logged = {row["key"]: float(row["value"]) for row in csv.DictReader(f)}
    alg = cfg.algorithm
    per100 = 100.0 / episodes
    il_collect = logged.get("time/il_collect_s", 0.0) * per100
    il_fit_epoch = (logged.get("time/il_total_s", 0.0) - logged.get("time/il_collect_s", 0.0)) * per100
    rl_collect = summary["time"]["collect_s"] * per100
    rl_update = summary["time"]["update_s"] * per100
    il_on = bool(alg.imitation)
    full = {
        "il_collect": il_collect * 3000 / 100 if il_on else 0.0,
        "il_fit": il_fit_epoch * 3000 / 100 * 50 if il_on else 0.0,
        "rl_collect": rl_collect * 10_000 / 100,
        "rl_update": rl_update * 10_000 / 100,
    }
    return {"il_collect": il_collect, "il_fit_epoch": il_fit_epoch, "rl_collect": rl_collect,
            "rl_update": rl_update, "full_h": sum(full.values()) / 3600, **{f"full_{k}_h": v / 3600 for k, v in full.items()}}


@one_line_errors("astg-bench-train")
def main(argv: list[str] | None = None) -> int:
    torch.set_num_threads(1)
    parser = argparse.ArgumentParser(prog="astg-bench-train", description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", nargs="+", default=["sarl", "astg"], choices=sorted(MODELS))
    parser.add_argument("--episodes", type=int, default=100, help="IL and RL episodes timed per model")
    parser.add_argument("--env-batch", type=int, default=16, help="worlds collected in parallel")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    rows = {m: run_one(m, args.episodes, args.env_batch, args.seed) for m in args.models}
    if "astg" in rows:  # the reference: the same RL updates as plain eager steps (models/plain.py)
        plain_ms = plain_update_ms(7, repeats=30)  # the training world: 5 dynamic + 2 static
        plain = dict(rows["astg"], rl_update=plain_ms * 100 * 100 / 1000)  # 100 updates x 100 episodes
        plain["full_rl_update_h"] = plain["rl_update"] * 10_000 / 100 / 3600
        plain["full_h"] = rows["astg"]["full_h"] - rows["astg"]["full_rl_update_h"] + plain["full_rl_update_h"]
        rows["astg, plain eager updates"] = plain
    print(f"\nseconds per 100 episodes (one thread, env_batch {args.env_batch}, torch {torch.__version__})\n")
    print("| model | IL collect | IL fit, 1 epoch | RL collect | RL updates | full protocol (h) | of which RL updates (h) |")
    print("|---|---|---|---|---|---|---|")
    for m, r in rows.items():
        print(f"| {m} | {r['il_collect']:.1f} | {r['il_fit_epoch']:.1f} | {r['rl_collect']:.1f} | "
              f"{r['rl_update']:.1f} | {r['full_h']:.2f} | {r['full_rl_update_h']:.2f} |")
    print(f"\nfull protocol = IL 3000 episodes x 50 epochs + RL 10,000 episodes (no imitation for SG-DQN); "
          f"CrowdNav's SARL: about {CROWDNAV_SARL_PROTOCOL_H:.0f} h here")
    if "astg" in rows:
        print("'astg, plain eager updates': the astg row with its RL updates timed as plain eager steps "
              "(target on the batch, 7 humans, no buffer sampling) in this run: the reference of issue #10")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
