"""The run folder: a fresh run writes its resolved config; a resumed run reads it and its last checkpoint.

A run folder describes itself: ``config.yaml`` (the resolved config), ``last.pt`` (everything a
resume needs), ``best.pt`` (the best validated weights), ``log.csv`` and ``summary.json``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from omegaconf import OmegaConf

from astg_rl.checkpoint import load_checkpoint, save_checkpoint
from astg_rl.config import ConfigError
from astg_rl.io import atomic_write
from astg_rl.learning.config import TrainConfig, train_config

LAST, BEST, CONFIG = "last.pt", "best.pt", "config.yaml"


def prepare_run(raw: Mapping[str, Any], run_dir: Path,
                overrides: list[str]) -> tuple[dict[str, Any], TrainConfig, dict | None]:
    """(resolved config mapping, typed config, last checkpoint or None) for ``run_dir``.

    ``raw`` is the resolved config. A fresh run validates it and writes ``config.yaml``; a resume
    (``raw["resume"]`` set) takes the config from the folder and loads ``last.pt`` when it exists.
    """
    if raw.get("resume"):
        extra = [o for o in overrides if not o.startswith("resume=")]
        if extra:
            raise ConfigError(f"resume: a resumed run takes its config from its folder; drop {extra}")
        saved = run_dir / CONFIG
        if not saved.is_file():
            raise ConfigError(f"resume: {str(run_dir)!r} is not a run folder (no config.yaml)")
        resolved = OmegaConf.to_container(OmegaConf.load(saved), resolve=True)
        cfg = train_config(resolved)
        last = run_dir / LAST
        state = load_checkpoint(last, expect=resolved) if last.exists() else None
        return resolved, cfg, state
    resolved = {**raw, "resume": None}
    cfg = train_config(resolved)
    run_dir.mkdir(parents=True, exist_ok=True)
    if (run_dir / LAST).exists():
        raise ConfigError(f"run_dir: {str(run_dir)!r} already holds a run; use resume={run_dir} to continue it")
    atomic_write(str(run_dir / CONFIG), lambda p: OmegaConf.save(OmegaConf.create(resolved), p))
    return resolved, cfg, None


def save_best(run_dir: Path, resolved: Mapping[str, Any], weights, best: dict[str, float]) -> None:
    """best.pt: the weights of the best validation so far and their metrics."""
    save_checkpoint(run_dir / BEST, {"config": dict(resolved), "model": weights.state_dict(), "best": best})


def load_best_weights(run_dir: Path, resolved: Mapping[str, Any]) -> dict | None:
    """The state dict of best.pt, or None before any validation."""
    path = run_dir / BEST
    return load_checkpoint(path, expect=dict(resolved))["model"] if path.exists() else None
