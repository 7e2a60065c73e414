"""Ctrl-C and SIGTERM: the same way out, never inside an FMU call.

SIGTERM (from ``timeout``, a batch scheduler, ``kill``) is handled like SIGINT: :func:`install`
makes it raise :class:`Terminated`, a KeyboardInterrupt, so every clean-up that an interrupted run
does (temporary folders, partial results, FMUs terminated and freed, a sweep's cluster closed)
happens for both, and the command line exits with 128 + the signal's number (130, 143).

A KeyboardInterrupt raised inside an FMU's Python code would fail that call (fmi2Error with the
FMUs' own binary, fmi2Fatal with pythonfmu's); :func:`deferred_interrupt` turns both signals into a
flag while the FMUs run, and the master loop stops at the next exchange, outside any FMU call."""
from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType

#: the signals that stop a run
SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Terminated(KeyboardInterrupt):
    """The process was asked to stop by a signal other than SIGINT (``signum``)."""

    def __init__(self, signum: int = signal.SIGTERM):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def interruption(signum: int) -> KeyboardInterrupt:
    """The exception a stop by ``signum`` raises."""
    return KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)


def exit_status(err: KeyboardInterrupt) -> int:
    """128 + the signal's number: 130 for Ctrl-C, 143 for SIGTERM."""
    return 128 + (err.signum if isinstance(err, Terminated) else int(signal.SIGINT))


#: the signals received since :func:`install` (a library that swallows the exception one raised,
#: e.g. in an import, does not make it forgotten: :func:`checkpoint` raises it again)
PENDING: list[int] = []


def _raise(signum: int, frame: FrameType | None) -> None:
    PENDING.append(signum)
    raise interruption(signum)


def install() -> None:
    """SIGINT and SIGTERM raise their exception (:func:`interruption`) from now on, and are
    remembered (:func:`checkpoint`), in the main thread; elsewhere nothing is changed. A signal the
    parent had ignored stays ignored (a background job's SIGINT, ``nohup``)."""
    if threading.current_thread() is not threading.main_thread():
        return
    for s in SIGNALS:
        if signal.getsignal(s) in (signal.SIG_DFL, signal.default_int_handler):
            signal.signal(s, _raise)


def checkpoint() -> None:
    """Raise the exception of a signal received before, if any (one that a library swallowed)."""
    if PENDING:
        raise interruption(PENDING[0])


@contextmanager
def deferred_interrupt() -> Iterator[Callable[[], bool]]:
    """Within: SIGINT and SIGTERM only set a flag; yields ``interrupted()``. On leaving normally
    with the flag set, raises the signal's exception (:func:`interruption`). Outside the main
    thread, nothing is changed."""
    if threading.current_thread() is not threading.main_thread():
        yield lambda: False
        return
    checkpoint()
    hits: list[int] = []

    def handler(signum: int, frame: FrameType | None) -> None:
        hits.append(signum)

    previous = {s: signal.signal(s, handler) for s in SIGNALS if signal.getsignal(s) is not signal.SIG_IGN}
    try:
        yield lambda: bool(hits)
    except KeyboardInterrupt:                   # the loop stopped on the flag: say which signal it was
        if hits:
            raise interruption(hits[0]) from None
        raise
    finally:
        for s, old in previous.items():
            signal.signal(s, old)
    if hits:
        raise interruption(hits[0])
