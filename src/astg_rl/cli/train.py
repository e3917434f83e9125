"""``astg-train``: Deep V-learning of a crowd-navigation value network (SPEC §2), from Hydra configs.

    astg-train                                        # ASTG on the training world, the SPEC protocol
    astg-train experiment=quickstart                  # a few minutes
    astg-train model=sarl seed=1 env_batch=32
    astg-train -m model=astg,sarl seed=0,1,2          # a sweep
    astg-train resume=runs/astg-train_mix-s0-...      # continue a killed run from its last checkpoint

The run itself is :func:`astg_rl.learning.train.train`; this module is the Hydra entry point.
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig

from astg_rl.cli import one_line_errors
from astg_rl.config import CONFIG_DIR
from astg_rl.learning.train import train


@hydra.main(config_path=str(CONFIG_DIR), config_name="train", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> None:
    from hydra.core.hydra_config import HydraConfig

    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    code = _train(cfg, run_dir, list(hc.overrides.task))
    if code:
        if run_dir.is_dir() and not any(run_dir.iterdir()):
            run_dir.rmdir()  # Hydra made the folder; leave nothing behind for a config that never ran
        sys.exit(code)  # SystemExit passes through Hydra


@one_line_errors("astg-train")
def _train(cfg: DictConfig, run_dir: Path, overrides: list[str]) -> int:
    train(cfg, run_dir, overrides)
    return 0


def main() -> None:
    """Console entry point (``astg-train``)."""
    torch.set_num_threads(1)
    _hydra_main()


if __name__ == "__main__":
    main()
