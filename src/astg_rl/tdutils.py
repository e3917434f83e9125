"""Small tensordict helpers shared by the simulator and the models."""

from __future__ import annotations

from typing import Any, Mapping

import torch
from tensordict import TensorDict, TensorDictBase


def require(td: TensorDictBase, key: Any, where: str):
    """``td.get(key)``, or a KeyError naming the missing key (tensordict returns None otherwise)."""
    value = td.get(key, None)
    if value is None:
        raise KeyError(f"{where}: missing key {key!r} in the tensordict")
    return value


def entries(td: TensorDictBase, keys: tuple, where: str) -> dict[Any, torch.Tensor]:
    """``{key: td[key]}`` for keys that are a string or a pair of strings, read straight from the
    tensordict's own dicts (a nested ``td.get`` costs more than one world's step arithmetic); a KeyError
    names a missing key as :func:`require` does."""
    out = {}
    for key in keys:
        node, leaf = (td, key) if isinstance(key, str) else (td._get_str(key[0], None), key[1])
        value = None if node is None else node._get_str(leaf, None)
        if value is None:
            raise KeyError(f"{where}: missing key {key!r} in the tensordict")
        out[key] = value
    return out


def nested_tensordict(entries: Mapping[Any, torch.Tensor], batch_size: torch.Size,
                      device: torch.device | None) -> TensorDict:
    """A TensorDict of ``entries`` (keys a string or a pair of strings) without TensorDict's checks:
    for the env's own step output, whose shapes lead with ``batch_size`` by construction (building it
    through ``TensorDict(...)`` costs more than the step's arithmetic for one world)."""
    nested: dict[str, Any] = {}
    for key, value in entries.items():
        if isinstance(key, tuple):
            nested.setdefault(key[0], {})[key[1]] = value
        else:
            nested[key] = value
    return TensorDict._new_unsafe(nested, batch_size=batch_size, device=device)


def module_device(module: torch.nn.Module) -> torch.device:
    """Where ``module``'s parameters are (the CPU for a module without any)."""
    param = next(module.parameters(), None)
    return torch.device("cpu") if param is None else param.device
