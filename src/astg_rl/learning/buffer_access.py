"""The two places the trainer reaches inside TorchRL's replay buffer, behind one adapter.

TorchRL has no public API for either: putting the round-robin writer at a given position (the compact
state rebuilds a buffer at the positions its rounds had, :mod:`replay_log`) and writing a new entry into
every stored row without marking unwritten rows as filled (the cached target outputs,
:mod:`target_cache`). ``tests/test_buffer_access.py`` checks both against the TorchRL installed, so an
upgrade that moves them fails there, by name, and not in a resumed run.
"""

from __future__ import annotations

from tensordict import TensorDictBase


def set_write_position(buffer, frames_written: int, capacity: int) -> None:
    """Puts ``buffer``'s round-robin writer where ``frames_written`` writes leave it: the next row goes
    to ``frames_written % capacity`` (TorchRL's ``RoundRobinWriter._cursor`` and ``_write_count``)."""
    writer = buffer._writer
    writer._cursor = frames_written % capacity
    writer._write_count = frames_written


def stored_rows(buffer) -> TensorDictBase:
    """The TensorDict [capacity] ``buffer`` samples from, to write into in place (``LazyTensorStorage``'s
    own ``_storage``): setting a new key through ``storage.set()`` would, in TorchRL 0.14, mark the whole
    capacity as filled (``len(buffer)`` would jump to the capacity)."""
    return buffer.storage._storage
