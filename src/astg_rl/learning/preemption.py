"""Stopping a run on a cluster's signal with its state saved (SLURM's SIGTERM before a kill, the SIGUSR1 /
SIGUSR2 that ``--signal`` or submitit's ``signal_delay_s`` sends before a time limit or a preemption).

While :func:`stopping_on_signals` is active, the first such signal is remembered. In the RL loop the
trainer finishes the round it is in (its updates, a validation that falls due, a checkpoint that falls
due), writes ``last.pt`` and raises :class:`Preempted`; the run resumes exactly from there (``astg-train
resume=<run dir>``, or the requeued job of a sweep, which continues its folder). Anywhere else (imitation,
the final test) the signal raises :class:`Preempted` at once, and the run resumes from its last
checkpoint. The process then ends as the signal's previous handler would have it: submitit's handler
requeues the job, the default one ends the process with 128 + the signal's number.
"""

from __future__ import annotations

import signal
from contextlib import contextmanager
from typing import Iterator

SIGNALS = (signal.SIGTERM, signal.SIGUSR1, signal.SIGUSR2)


class Preempted(BaseException):
    """The run stopped on ``signum``; its state is in its folder. ``previous`` is the signal's handler
    before the run took it (to hand the signal on once the state is saved). A BaseException, as
    KeyboardInterrupt is: raised by a handler anywhere, no library's ``except Exception`` may swallow it."""

    def __init__(self, signum: int, previous):
        super().__init__(f"stopped by {signal.Signals(signum).name}")
        self.signum, self.previous = signum, previous


class SignalWatch:
    """The first cluster signal received, and whether it may wait for the end of the current round."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.deferred = False  # True inside an RL round: the trainer stops at its end
        self.previous: dict[int, object] = {}

    def handle(self, signum: int, frame) -> None:
        if self.signum is None:
            self.signum = signum
        if not self.deferred:
            raise Preempted(signum, self.previous.get(signum))

    def check(self) -> None:
        """Raises :class:`Preempted` if a signal came (called once the round's state is saved)."""
        if self.signum is not None:
            raise Preempted(self.signum, self.previous.get(self.signum))

    @contextmanager
    def rounds(self) -> Iterator[None]:
        """A block in which a signal waits for :meth:`check` (the RL loop)."""
        self.deferred = True
        try:
            yield
        finally:
            self.deferred = False


@contextmanager
def stopping_on_signals() -> Iterator[SignalWatch]:
    """Takes SIGTERM, SIGUSR1 and SIGUSR2 for the block (main thread only; elsewhere a no-op watch)."""
    import threading

    watch = SignalWatch()
    if threading.current_thread() is not threading.main_thread():
        yield watch
        return
    for signum in SIGNALS:
        watch.previous[signum] = signal.signal(signum, watch.handle)
    try:
        yield watch
    finally:
        for signum, handler in watch.previous.items():
            signal.signal(signum, handler if handler is not None else signal.SIG_DFL)


def hand_on(err: Preempted) -> int:
    """Gives the signal to its previous handler (submitit's requeues the job); returns the exit code of a
    process that ends on it by default (128 + the signal's number)."""
    previous = err.previous
    if callable(previous):
        previous(err.signum, None)
    return 128 + err.signum
