"""The target network's output at s', cached per target copy in the replay buffer.

Between two target copies the target network is constant, so V_target(s') (SG-DQN: Q_target(s', ·))
is computed once for every stored transition when the target is copied (:meth:`TargetCache.refresh`)
and for new transitions as they are stored (:meth:`TargetCache.annotate`), instead of a target forward
on every sampled batch. Rows are always evaluated in padded chunks of the same size, so a row's value
depends only on that row (and the target weights): a resumed run that refreshes its rebuilt buffer gets
the very values the uninterrupted run had cached.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase

from astg_rl.envs.crowd_nav import OBSERVATION_KEYS
from astg_rl.learning.buffer_access import stored_rows
from astg_rl.learning.losses import TARGET_OUTPUT, TargetLoss

CHUNK = 1024  # rows per target forward (fixed: every row is evaluated in a batch of this size)


class TargetCache:
    def __init__(self, loss: TargetLoss, chunk: int = CHUNK):
        self.loss, self.chunk = loss, chunk

    @torch.no_grad()
    def outputs(self, transitions: TensorDictBase) -> torch.Tensor:
        """The target outputs at ("next", ...) of ``transitions`` [M], in padded chunks of ``chunk`` rows,
        computed on the networks' device and returned where ``transitions`` are."""
        nxt = transitions.get("next")
        device, home = self.loss.device, nxt.get(OBSERVATION_KEYS[0]).device
        parts = []
        for start in range(0, nxt.shape[0], self.chunk):
            part = nxt[start:start + self.chunk]
            n = part.shape[0]
            if n < self.chunk:  # pad with copies of its first row, so every call has the same shape
                part = torch.cat([part, part[:1].expand(self.chunk - n).clone()])
            parts.append(self.loss.target_outputs(part.to(device))[:n].to(home))
        return torch.cat(parts)

    def annotate(self, transitions: TensorDictBase) -> TensorDictBase:
        """Adds the cached entry to new transitions before they are stored."""
        transitions.set(TARGET_OUTPUT, self.outputs(transitions))
        return transitions

    @torch.no_grad()
    def refresh(self, buffer) -> None:
        """Recomputes the cached entry of every stored transition (after a target copy or a resume)."""
        n = len(buffer)
        if n == 0:
            return
        rows = stored_rows(buffer)  # the TensorDict [capacity] the buffer samples from
        values = self.outputs(rows[:n])
        if TARGET_OUTPUT not in rows.keys(True):
            rows.set(TARGET_OUTPUT, torch.zeros(rows.shape[0], *values.shape[1:], dtype=values.dtype))
        rows.get(TARGET_OUTPUT)[:n] = values
