"""Signal handlers that never fire inside an import.

An exception raised while a C extension initialises (numpy, onnxruntime, scipy) comes out as
``ImportError: initialization failed`` instead of the interrupt, and leaves a half-imported
module.  :func:`handler` therefore defers the interrupt while any frame on the stack is the
import machinery's, and raises it a few milliseconds later, once the import is done
(SIGALRM re-checks).  Standard library only: ``__main__`` installs it before any heavy import.
"""

from __future__ import annotations

import signal
import sys

_PENDING: list = []
_RECHECK_S = 0.01


def _importing(frame) -> bool:
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


def _fire(frame) -> None:
    if not _PENDING:
        return
    if _importing(frame):
        signal.setitimer(signal.ITIMER_REAL, _RECHECK_S)
        return
    signum, make = _PENDING.pop()
    _PENDING.clear()
    raise make(signum)


def _on_alarm(signum, frame) -> None:
    _fire(frame)


def handler(make):
    """A handler for SIGINT / SIGTERM that raises ``make(signum)`` (an exception), deferred
    while an import is under way."""

    def on_signal(signum, frame):
        _PENDING.append((signum, make))
        if hasattr(signal, "setitimer") and _importing(frame):
            signal.signal(signal.SIGALRM, _on_alarm)
            signal.setitimer(signal.ITIMER_REAL, _RECHECK_S)
            return
        _fire(None)

    return on_signal


def keyboard_interrupt(signum) -> BaseException:
    return KeyboardInterrupt()


def install_start_up_handler() -> None:
    """Ctrl-C during start-up: KeyboardInterrupt, never inside an import (exit 130)."""
    if sys.platform != "win32":
        signal.signal(signal.SIGINT, handler(keyboard_interrupt))
