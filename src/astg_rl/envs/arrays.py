"""One arithmetic for torch tensors and NumPy arrays: the few operations the simulator's step needs.

The step's functions (:mod:`astg_rl.envs.dynamics`) take either kind of array and call
``ops(x)`` for what the two spell differently. The simulator runs them on NumPy: one world's arrays
hold a few numbers, where a NumPy operation costs a third of a torch one (about 0.7 µs against 2–5 µs
here). The lookahead runs them on torch, over [B, K] candidates. Every operation gives the same
float32 bits on both (``tests/test_arrays.py``), so the simulator's step and the lookahead never
disagree, and a trajectory is what it was when the step ran on torch:

- elementwise arithmetic, comparisons, ``where``, ``min`` and the two-term sums are exact IEEE
  operations on both;
- the Euclidean norm is torch's own, on the NumPy array's memory: torch computes
  ``sqrt(fma(y, y, x·x))`` in float32, which no NumPy expression rounds alike;
- sin, cos and atan2 (a unicycle's turn) run on torch for the same reason (:func:`on_torch`).
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
import torch

Array = Any  # a torch.Tensor or a np.ndarray


class TorchOps:
    """The operations on torch tensors (what the step's functions called before there were two kinds)."""

    where = staticmethod(torch.where)
    full_like = staticmethod(torch.full_like)
    zeros_like = staticmethod(torch.zeros_like)
    ones_like = staticmethod(torch.ones_like)

    @staticmethod
    def broadcast(*arrays: torch.Tensor) -> list[torch.Tensor]:
        return torch.broadcast_tensors(*arrays)

    @staticmethod
    def norm(x: torch.Tensor, keepdim: bool = False) -> torch.Tensor:
        """Euclidean norm over the last dim."""
        return x.norm(dim=-1, keepdim=keepdim)

    @staticmethod
    def amin(x: torch.Tensor) -> torch.Tensor:
        """Smallest entry over the last dim, kept as a dim of size 1."""
        return x.min(dim=-1, keepdim=True).values

    @staticmethod
    def clamp(x: torch.Tensor, low: float | None = None, high: float | None = None) -> torch.Tensor:
        return x.clamp(low, high)

    @staticmethod
    def cat(arrays: list[torch.Tensor], axis: int = -1) -> torch.Tensor:
        return torch.cat(arrays, dim=axis)

    @staticmethod
    def expand(x: torch.Tensor, shape: tuple[int, ...]) -> torch.Tensor:
        return x.expand(*shape)

    @staticmethod
    def ints(shape: tuple[int, ...], value: int) -> torch.Tensor:
        """An int64 array of ``shape`` filled with ``value``."""
        return torch.full(shape, value, dtype=torch.int64)

    @staticmethod
    def full(shape: tuple[int, ...], value: float, x: torch.Tensor) -> torch.Tensor:
        """An array of ``shape`` and x's dtype filled with ``value``."""
        return torch.full(shape, value, dtype=x.dtype)

    @staticmethod
    def like(value: Any, x: torch.Tensor) -> torch.Tensor:
        """``value`` (a number or an array) as an array of x's dtype."""
        return torch.as_tensor(value, dtype=x.dtype)


class NumpyOps:
    """The same operations on NumPy arrays, bit for bit (see the module's docstring)."""

    where = staticmethod(np.where)
    full_like = staticmethod(np.full_like)
    zeros_like = staticmethod(np.zeros_like)
    ones_like = staticmethod(np.ones_like)

    @staticmethod
    def broadcast(*arrays: np.ndarray) -> list[np.ndarray]:
        shape = arrays[0].shape
        return list(arrays) if all(a.shape == shape for a in arrays) else np.broadcast_arrays(*arrays)

    @staticmethod
    def norm(x: np.ndarray, keepdim: bool = False) -> np.ndarray:
        # Tensor.norm(dim=-1) is linalg.vector_norm below two Python layers: the same kernel, called directly
        return torch.linalg.vector_norm(torch.from_numpy(np.ascontiguousarray(x)), dim=-1, keepdim=keepdim).numpy()

    @staticmethod
    def amin(x: np.ndarray) -> np.ndarray:
        return x.min(axis=-1, keepdims=True)

    @staticmethod
    def clamp(x: np.ndarray, low: float | None = None, high: float | None = None) -> np.ndarray:
        # maximum then minimum: torch.clamp's result (NaN stays NaN), at half np.clip's cost
        x = x if low is None else np.maximum(x, low)
        return x if high is None else np.minimum(x, high)

    @staticmethod
    def cat(arrays: list[np.ndarray], axis: int = -1) -> np.ndarray:
        return np.concatenate(arrays, axis=axis)

    @staticmethod
    def expand(x: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
        return x if x.shape == tuple(shape) else np.broadcast_to(x, shape)

    @staticmethod
    def ints(shape: tuple[int, ...], value: int) -> np.ndarray:
        return np.full(shape, value, dtype=np.int64)

    @staticmethod
    def full(shape: tuple[int, ...], value: float, x: np.ndarray) -> np.ndarray:
        return np.full(shape, value, dtype=x.dtype)

    @staticmethod
    def like(value: Any, x: np.ndarray) -> np.ndarray:
        return np.asarray(value, dtype=x.dtype)


def lead_shape(a: tuple[int, ...], b: tuple[int, ...]) -> tuple[int, ...]:
    """The broadcast of two shapes (``torch.broadcast_shapes``, at no cost when they are equal)."""
    return tuple(a) if tuple(a) == tuple(b) else tuple(torch.broadcast_shapes(a, b))


def ops(x: Array) -> type[TorchOps] | type[NumpyOps]:
    """The operations for ``x``'s kind of array."""
    return NumpyOps if isinstance(x, np.ndarray) else TorchOps


def on_torch(fn: Callable[..., torch.Tensor], *arrays: Array) -> Array:
    """``fn`` of ``arrays`` computed on torch, returned as the arrays' kind (NumPy in, NumPy out): for
    what must round as torch rounds (transcendental functions)."""
    if not isinstance(arrays[0], np.ndarray):
        return fn(*arrays)
    return fn(*(torch.from_numpy(np.ascontiguousarray(a)) for a in arrays)).numpy()


def as_torch(x: Array) -> torch.Tensor:
    """A torch view of ``x`` (no copy for a NumPy array)."""
    return torch.from_numpy(x) if isinstance(x, np.ndarray) else x
