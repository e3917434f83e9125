"""Small tensordict helpers shared by the simulator and the models."""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDictBase


def require(td: TensorDictBase, key: Any, where: str):
    """``td.get(key)``, or a KeyError naming the missing key (tensordict returns None otherwise)."""
    value = td.get(key, None)
    if value is None:
        raise KeyError(f"{where}: missing key {key!r} in the tensordict")
    return value


def module_device(module: torch.nn.Module) -> torch.device:
    """Where ``module``'s parameters are (the CPU for a module without any)."""
    param = next(module.parameters(), None)
    return torch.device("cpu") if param is None else param.device
