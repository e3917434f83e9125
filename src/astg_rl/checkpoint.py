"""Atomic checkpoints with clear errors for corrupt or mismatched files (training writes them,
evaluation reads them)."""

from __future__ import annotations

import hashlib
import pickle
import warnings
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from astg_rl.io import atomic_write, first_line

FORMAT = 3  # bump when the layout changes (2: typed algorithm section; 3: compact state with a replay log)
MUST_MATCH = ("env", "model", "algorithm", "seed")  # config sections a checkpoint is bound to


class CheckpointError(RuntimeError):
    """A checkpoint is missing, corrupt, of another format, or from a different config."""


class NonFiniteError(RuntimeError):
    """A loss or a network's weights are not finite numbers: the training diverged."""


def non_finite_weights(weights: Any) -> list[str]:
    """The names of the tensors of a state dict that hold a NaN or an infinity."""
    import torch  # only to read or write a file: a check of a config loads no torch

    if not isinstance(weights, dict):
        return []
    return [name for name, t in weights.items()
            if isinstance(t, torch.Tensor) and t.is_floating_point() and not bool(torch.isfinite(t).all())]


def save_checkpoint(path: Path | str, state: dict[str, Any]) -> None:
    """torch.save through a temporary file and a rename: a kill leaves the old file or the new one.
    Weights (``state["model"]``) that are not finite are refused: the previous file stays."""
    import torch  # only to read or write a file: a check of a config loads no torch

    bad = non_finite_weights(state.get("model"))
    if bad:
        kept = "; its previous version is intact" if Path(path).exists() else ""
        raise NonFiniteError(f"training diverged: weights {bad[:3]} are not finite; {str(path)!r} was not "
                             f"written{kept}")
    atomic_write(str(path), lambda tmp: torch.save({"format": FORMAT, **state, DIGEST: state_digest(state)}, tmp))


DIGEST = "digest"  # sha256 of everything else in the checkpoint (checked on load; older files have none)


def state_digest(state: Any) -> str:
    """A sha256 over a checkpoint's content: every tensor's dtype, shape and bytes and every plain value,
    in key order, so that one flipped byte anywhere in it shows."""
    import torch  # only to read or write a file: a check of a config loads no torch

    h = hashlib.sha256()

    def feed(node: Any) -> None:
        if isinstance(node, torch.Tensor):
            t = node.detach().cpu().contiguous()
            h.update(f"T{t.dtype}{tuple(t.shape)}".encode())
            h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes() if t.numel() else b"")
        elif isinstance(node, dict):
            keys = sorted((k for k in node if node is not state or k not in ("format", DIGEST)), key=repr)
            h.update(f"D{len(keys)}".encode())
            for key in keys:
                h.update(repr(key).encode())
                feed(node[key])
        elif isinstance(node, (list, tuple)):
            h.update(f"L{len(node)}".encode())
            for item in node:
                feed(item)
        else:
            h.update(f"V{node!r}".encode())

    feed(state)
    return h.hexdigest()


def existing_file(path: Path | str) -> Path:
    """``path`` as a Path, or CheckpointError when no file is there (checked before torch is imported)."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {str(path)!r}: no such file")
    return path


def load_checkpoint(path: Path | str, expect: DictConfig | dict | None = None) -> dict[str, Any]:
    """Loads a checkpoint; with ``expect``, checks that it was written under the same env, model,
    algorithm and seed."""
    path = existing_file(path)
    import torch  # only to read or write a file: a check of a config loads no torch

    try:
        with warnings.catch_warnings():  # torch's warnings about a foreign file (its pickle protocol, ...) would
            warnings.simplefilter("ignore")  # come before our one line; what matters is whether it loads
            state = torch.load(path, map_location="cpu", weights_only=True)  # plain containers only: no code runs
    except pickle.UnpicklingError as err:
        if "weights only" in str(err).lower():
            raise CheckpointError(f"checkpoint {str(path)!r} holds objects other than tensors and plain containers; "
                                  f"refused (a checkpoint is loaded with weights_only=True, never as code)") from None
        raise CheckpointError(f"checkpoint {str(path)!r} is corrupt or not a checkpoint "
                              f"({type(err).__name__}: {first_line(err)})") from None
    except Exception as err:  # torch raises several types for truncated or foreign files
        raise CheckpointError(f"checkpoint {str(path)!r} is corrupt or not a checkpoint "
                              f"({type(err).__name__}: {first_line(err)})") from None
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {str(path)!r}: not an astg-rl checkpoint of format {FORMAT}")
    saved = state.pop(DIGEST, None)
    if saved is not None and saved != state_digest(state):
        raise CheckpointError(f"checkpoint {str(path)!r}: its content does not match its digest (the file was "
                              f"changed or damaged after it was written); refused")
    bad = non_finite_weights(state.get("model"))
    if bad:
        raise CheckpointError(f"checkpoint {str(path)!r}: weights {bad[:3]} are not finite (a diverged run); refused")
    if expect is not None:
        want = OmegaConf.to_container(expect, resolve=True) if isinstance(expect, DictConfig) else expect
        have = state.get("config", {})
        for key in MUST_MATCH:
            if have.get(key) != want.get(key):
                raise CheckpointError(f"checkpoint {str(path)!r} was trained with a different {key!r} config "
                                      f"({have.get(key)!r} != {want.get(key)!r})")
    return state
