"""Ctrl-C during an FMU run: never inside an FMU call.

A KeyboardInterrupt raised inside an FMU's Python code would fail that call (fmi2Error with the FMUs'
own binary, fmi2Fatal with pythonfmu's); :func:`deferred_interrupt` turns SIGINT into a flag while
the FMUs run, and the master loop stops at the next exchange, outside any FMU call, so that the
FMUs are terminated and freed and every temporary folder is removed on the way out."""
from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType


@contextmanager
def deferred_interrupt() -> Iterator[Callable[[], bool]]:
    """Within: SIGINT only sets a flag; yields ``interrupted()``. On leaving normally with the flag
    set, raises KeyboardInterrupt. Outside the main thread, nothing is changed."""
    if threading.current_thread() is not threading.main_thread():
        yield lambda: False
        return
    hits: list[int] = []

    def handler(signum: int, frame: FrameType | None) -> None:
        hits.append(signum)

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield lambda: bool(hits)
    finally:
        signal.signal(signal.SIGINT, previous)
    if hits:
        raise KeyboardInterrupt
