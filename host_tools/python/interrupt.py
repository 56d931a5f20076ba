"""Ctrl-C and `kill` for a Python host program: the Python side of host_tools/common/interrupt.hpp.

The first SIGINT or SIGTERM asks the program to stop: KeyboardInterrupt in the main thread, where the program keeps
what is whole and exits 130. Later ones are counted and change nothing, so what the program does while it stops
(writing the rows that finished, closing a cluster) is not cut short: a second Ctrl-C, or `timeout -s INT` (the
child, then its process group), never loses what one signal keeps. held() keeps both signals off for a write.
"""
import signal
import threading
from contextlib import contextmanager

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_first = None
_count = 0


def _on_signal(signum, frame):
    global _first, _count
    _count += 1
    if _first is None:
        _first = signum
        raise KeyboardInterrupt


def install():
    for s in STOP_SIGNALS:
        signal.signal(s, _on_signal)


def interrupted():
    return _first is not None


def text():
    """'SIGINT', with the later signals: 'SIGINT (and 2 more signals while it stopped)'."""
    name = signal.Signals(_first).name if _first else ""
    later = _count - 1
    return name if later <= 0 else f"{name} (and {later} more signal{'' if later == 1 else 's'} while it stopped)"


@contextmanager
def held():
    """SIGINT and SIGTERM wait until the block is done (main thread; elsewhere signals go to the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, set(STOP_SIGNALS))
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
