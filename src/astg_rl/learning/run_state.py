"""The training state, registered once: what ``last.pt`` holds, how a resume checks and restores it.

:data:`RUN_STATE` names every entry of ``last.pt`` beside its config and the types its value may have;
a run binds each name to the live component that saves and restores it (:class:`RunState`), so saving,
restoring and the resume checks (:func:`check_resume_state`, before anything is written) all follow
from this one table. An entry a run leaves unbound, or binds without being in the table, is an error
at once. TorchRL's ``Checkpoint`` writes a folder (or a ZIP) of per-component files with its own
manifest; a run's ``last.pt`` is one ``torch.save`` file with our digest and config check
(:mod:`astg_rl.checkpoint`), which every committed run folder holds and resumes from, so the
registry is ours.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import torch

from astg_rl.checkpoint import CheckpointError
from astg_rl.io import first_line


@dataclass(frozen=True)
class StateEntry:
    """One entry of ``last.pt``: its name, the types its value may have (None: it may be null) and,
    for a mapping of counters, the types of the keys it must hold."""

    name: str
    types: tuple
    keys: Mapping[str, tuple] | None = None


COUNTERS = {"episodes": (int,), "updates": (int,), "il_done": (bool,), "collect_s": (int, float),
            "update_s": (int, float)}
RUN_STATE = (  # in the order last.pt has always held them
    StateEntry("model", (dict,)),  # the value network's weights
    StateEntry("loss", (dict,)),  # the loss module: the network and its frozen target copy
    StateEntry("optim", (dict,)),  # the RL optimizer
    StateEntry("target_copy", (dict,)),  # when the target was last copied
    StateEntry("buffer", (dict, None)),  # the replay buffer itself (checkpoint_buffer), or null: rebuilt by replay
    StateEntry("round_log", (dict,)),  # the compact buffer state: each kept round's counters and actions
    StateEntry("counters", (dict,), COUNTERS),  # episodes, updates, phase, times
    StateEntry("best", (dict, None)),  # the best validation so far
    StateEntry("rng", (dict,)),  # torch's, numpy's and Python's global generators
    StateEntry("actor_rng", (torch.Tensor,)),  # the actor's exploration generator
    StateEntry("env_counters", (dict, None)),  # the env's next episode per phase (sync collection)
    StateEntry("logger", (dict,)),  # where log.csv ends, the wandb run id, the wall time so far
)


def check_resume_state(state: Mapping[str, Any], path: Path) -> None:
    """Raises CheckpointError naming the first entry of a last.pt that a resume cannot use (missing, or
    of the wrong type), before anything in the folder is written."""
    def check(where: str, value: Any, types: tuple) -> None:
        if not (value is None and None in types) and not isinstance(value, tuple(t for t in types if t)):
            names = " or ".join("null" if t is None else t.__name__ for t in types)
            raise CheckpointError(f"checkpoint {str(path)!r}: {where} must be {names}, got {type(value).__name__}")

    for entry in RUN_STATE:
        if entry.name not in state:
            raise CheckpointError(f"checkpoint {str(path)!r}: no {entry.name!r} entry; it cannot be resumed")
        check(entry.name, state[entry.name], entry.types)
    for entry in RUN_STATE:
        for key, types in (entry.keys or {}).items():
            if key not in state[entry.name]:
                raise CheckpointError(f"checkpoint {str(path)!r}: no {entry.name}[{key!r}]; it cannot be resumed")
            value = state[entry.name][key]
            check(f"{entry.name}[{key!r}]", value, types)
            if types == (int,) and (isinstance(value, bool) or value < 0):
                raise CheckpointError(f"checkpoint {str(path)!r}: {entry.name}[{key!r}] must be >= 0, got {value!r}")


class RunState:
    """The live binding of :data:`RUN_STATE`: ``bind(name, save, load)`` for every entry (``load`` None:
    the trainer restores it itself, e.g. the counters it reads or the buffer it may rebuild), then
    :meth:`state_dict` is what last.pt holds and :meth:`restore` loads a checked state back."""

    def __init__(self) -> None:
        self._save: dict[str, Callable[[], Any]] = {}
        self._load: dict[str, Callable[[Any], None] | None] = {}

    def bind(self, name: str, save: Callable[[], Any], load: Callable[[Any], None] | None = None) -> None:
        if name not in {entry.name for entry in RUN_STATE}:
            raise KeyError(f"run state: {name!r} is no entry of RUN_STATE")
        self._save[name], self._load[name] = save, load

    def bind_component(self, name: str, component) -> None:
        """An entry saved by ``component.state_dict()`` and restored by ``component.load_state_dict``."""
        self.bind(name, component.state_dict, component.load_state_dict)

    def _check_bound(self) -> None:
        unbound = [entry.name for entry in RUN_STATE if entry.name not in self._save]
        if unbound:
            raise KeyError(f"run state: {unbound} not bound")

    def state_dict(self) -> dict[str, Any]:
        """Every entry's current value, in :data:`RUN_STATE`'s order."""
        self._check_bound()
        return {entry.name: self._save[entry.name]() for entry in RUN_STATE}

    def restore(self, state: Mapping[str, Any], path: Path, names: tuple[str, ...] | None = None) -> None:
        """Loads the bound entries (those of ``names``, in that order; default: every one with a loader);
        CheckpointError naming the entry that does not fit this run."""
        self._check_bound()
        for name in names if names is not None else [e.name for e in RUN_STATE if self._load[e.name]]:
            try:
                self._load[name](state[name])
            except (KeyError, RuntimeError, ValueError, TypeError) as err:
                raise CheckpointError(f"checkpoint {str(path)!r}: its {name!r} does not fit this run "
                                      f"({type(err).__name__}: {first_line(err)})") from None
