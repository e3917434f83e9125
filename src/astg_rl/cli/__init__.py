"""The console entry points, one module each, above every library module (nothing imports them):

| command | module |
|---|---|
| ``astg-train`` | :mod:`astg_rl.cli.train` |
| ``astg-eval`` | :mod:`astg_rl.cli.eval` (also renders) |
| ``astg-progress`` | :mod:`astg_rl.cli.progress` |
| ``astg-check-worlds`` | :mod:`astg_rl.cli.check_worlds` |

The benchmarks (``astg-bench-env``, ``astg-bench-models``, ``astg-bench-train``) are entry points too,
in :mod:`astg_rl.bench`.

A known error (bad config, corrupt checkpoint, a crowd that cannot be placed, a file that cannot be
written) ends each of them
with one line ``<command>: <problem>`` on stderr and exit code 2 (:func:`one_line_errors`).
"""

from __future__ import annotations

import functools
import sys
from typing import Callable

from astg_rl.checkpoint import CheckpointError, NonFiniteError
from astg_rl.config import ConfigError
from astg_rl.envs.scenarios import PlacementError
from astg_rl.io import WriteError

KNOWN_ERRORS = (ConfigError, CheckpointError, NonFiniteError, PlacementError, WriteError)
EXIT_BAD_INPUT = 2


def one_line_errors(prog: str, extra: tuple[type[BaseException], ...] = ()
                    ) -> Callable[[Callable[..., int]], Callable[..., int]]:
    """Decorates an entry point ``main(...) -> int``: a known error (or one of ``extra``) prints
    ``prog: message`` on stderr and makes it return 2 (the other exit codes are the function's own)."""

    def wrap(main: Callable[..., int]) -> Callable[..., int]:
        @functools.wraps(main)
        def guarded(*args, **kwargs) -> int:
            try:
                return main(*args, **kwargs)
            except (*KNOWN_ERRORS, *extra) as err:
                print(f"{prog}: {one_line(err)}", file=sys.stderr)
                return EXIT_BAD_INPUT

        return guarded

    return wrap


def one_line(err: BaseException) -> str:
    """The message of an error on one line (an OSError as ``path: reason``)."""
    if isinstance(err, OSError) and err.strerror:
        return f"{err.filename}: {err.strerror}" if err.filename else err.strerror
    return " ".join(line.strip() for line in str(err).splitlines() if line.strip()) or type(err).__name__


def quiet_torchrl() -> None:
    """TorchRL's INFO lines ("Initialized LazyTensorStorage ...", with raw colour codes in captured
    output) are left out of the commands' output; its warnings stay."""
    import logging

    logging.getLogger("torchrl").setLevel(logging.WARNING)
