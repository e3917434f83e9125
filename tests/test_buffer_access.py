"""The adapter over TorchRL's replay-buffer internals (astg_rl.learning.buffer_access) against the
TorchRL installed: these fail, by name, when an upgrade moves what the compact state and the target
cache rely on."""

from __future__ import annotations

import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from astg_rl.learning.buffer_access import set_write_position, stored_rows


def rows(start: int, n: int) -> TensorDict:
    return TensorDict({"x": torch.arange(start, start + n, dtype=torch.float32)}, batch_size=[n])


def test_the_writer_continues_from_the_position_set():
    """A buffer whose writer is put where 14 writes of a 10-row buffer leave it writes its next rows at
    4, 5, ... exactly as the buffer that made those 14 writes does (state, rows and length alike)."""
    written = TensorDictReplayBuffer(storage=LazyTensorStorage(10), batch_size=2)
    written.extend(rows(0, 10))
    written.extend(rows(10, 4))
    written.extend(rows(100, 3))
    rebuilt = TensorDictReplayBuffer(storage=LazyTensorStorage(10), batch_size=2)
    rebuilt.extend(rows(0, 10))
    rebuilt.extend(rows(10, 4))
    set_write_position(rebuilt, 0, 10)  # back to the start ...
    set_write_position(rebuilt, 14, 10)  # ... and where the 14 writes left it
    rebuilt.extend(rows(100, 3))
    assert rebuilt.state_dict()["_writer"] == written.state_dict()["_writer"]
    assert torch.equal(stored_rows(rebuilt)["x"], stored_rows(written)["x"])
    assert stored_rows(written)["x"][4:7].tolist() == [100.0, 101.0, 102.0] and len(rebuilt) == 10


def test_a_key_written_into_the_stored_rows_is_sampled_and_leaves_the_length():
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(100), batch_size=8)
    buffer.extend(rows(0, 5))
    stored = stored_rows(buffer)
    stored.set("y", torch.zeros(stored.shape[0]))
    stored.get("y")[:5] = stored.get("x")[:5] * 2
    assert len(buffer) == 5 and stored.shape[0] == 100
    sample = buffer.sample()
    assert torch.equal(sample["y"], sample["x"] * 2)
