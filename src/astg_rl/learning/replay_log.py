"""The replay buffer as a function of the worlds and the actions: a compact log that rebuilds it exactly.

Every world is a function of (seed, phase, episode) and the humans do not see the robot, so a
collection round is fixed by the env's episode counters at its start and the actions taken
([env_batch, max_steps], one byte each for 81 actions). :class:`RoundLog` keeps that for the rounds
whose transitions are still in the buffer (a few hundred kB for a full 100 000-transition buffer,
against ~150 MB for the buffer itself), and :func:`rebuild_buffer` replays them through a collector
built like the training one, writing each round at the buffer position it had: the rebuilt buffer
equals the original bit for bit (tested), in seconds.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from astg_rl.checkpoint import CheckpointError
from astg_rl.learning.buffer_access import set_write_position


class RoundLog:
    """Per collection round: the train-phase episode counters at its start and its actions [B, T].

    ``frames_per_round`` = B·T transitions are written to the buffer per round; ``capacity`` is the
    buffer's size. Rounds whose frames have all been overwritten are dropped.
    """

    def __init__(self, capacity: int, frames_per_round: int):
        self.capacity, self.frames_per_round = capacity, frames_per_round
        self.first_round = 0  # index (since the start of RL) of the oldest round kept
        self.counters: list[dict[str, int]] = []
        self.actions: list[torch.Tensor] = []

    def record(self, counters_at_start: Mapping[str, int], actions: torch.Tensor) -> None:
        """Adds one round; ``actions`` [B, T] are the indices the actor chose."""
        if actions.dtype.is_floating_point:
            raise TypeError("RoundLog: only discrete actions can be logged")
        small = torch.uint8 if (int(actions.max()) if actions.numel() else 0) < 256 else torch.int16
        self.counters.append(dict(counters_at_start))
        self.actions.append(actions.to(small).clone())
        keep = self.capacity // self.frames_per_round + 2  # every round with a frame still in the buffer
        while len(self.actions) > keep:
            self.actions.pop(0)
            self.counters.pop(0)
            self.first_round += 1

    def state_dict(self) -> dict[str, Any]:
        return {"capacity": self.capacity, "frames_per_round": self.frames_per_round,
                "first_round": self.first_round, "counters": list(self.counters), "actions": list(self.actions)}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        if (state["capacity"], state["frames_per_round"]) != (self.capacity, self.frames_per_round):
            raise CheckpointError(f"replay log: written for a buffer of {state['capacity']} and rounds of "
                                  f"{state['frames_per_round']} frames, this run has {self.capacity} and "
                                  f"{self.frames_per_round}")
        self.first_round = int(state["first_round"])
        self.counters = [dict(c) for c in state["counters"]]
        self.actions = list(state["actions"])


class ReplayActions(TensorDictModuleBase):
    """A policy that writes the logged actions of one round, one step per call ("action" [B])."""

    in_keys: list = []
    out_keys = ["action"]

    def __init__(self) -> None:
        super().__init__()
        self.actions: torch.Tensor | None = None
        self.step = 0

    def arm(self, actions: torch.Tensor) -> None:
        self.actions, self.step = actions.long(), 0

    def forward(self, td: TensorDictBase) -> TensorDictBase:
        if self.actions is None:  # a call while the collector is being built: any valid action
            td.set("action", torch.zeros(td.batch_size, dtype=torch.int64))
            return td
        if self.step >= self.actions.shape[1]:
            raise RuntimeError("ReplayActions: the collector asked for more steps than the round logged")
        td.set("action", self.actions[:, self.step])
        self.step += 1
        return td


def rebuild_buffer(log: RoundLog, buffer, make_collector, replay_keys, start_frame: int = 0,
                   prepare: Callable[[TensorDictBase], TensorDictBase] | None = None) -> None:
    """Refills ``buffer`` by replaying the logged rounds through ``make_collector(policy)``.

    Each round is written where it was: the writer starts at (frames before the oldest kept round)
    mod capacity, so positions, length and cursor equal the original buffer's. ``start_frame`` rows
    were written before the first round (kept demonstrations, already back in the buffer while the
    first round is still logged); ``prepare`` adds what the trainer adds to a round's rows before
    storing them.
    """
    if not log.actions:
        return
    policy = ReplayActions()
    collector = make_collector(policy)
    # the round-robin position is part of what sampling sees
    set_write_position(buffer, start_frame + log.first_round * log.frames_per_round, log.capacity)
    try:
        iterator = iter(collector)
        for counters, actions in zip(log.counters, log.actions):
            collector.env.load_episode_counters(counters)
            policy.arm(actions)
            data = next(iterator).reshape(-1)
            if policy.step != actions.shape[1]:
                raise CheckpointError(f"replay log: a round took {policy.step} steps, {actions.shape[1]} logged")
            logged = data.get("action")
            if not torch.equal(logged, actions.long().reshape(-1)):
                raise CheckpointError("replay log: the replayed actions differ from the logged ones")
            rows = data.select(*replay_keys).clone()
            buffer.extend(rows if prepare is None else prepare(rows))
    finally:
        collector.shutdown()
