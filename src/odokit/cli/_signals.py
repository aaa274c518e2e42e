"""Ctrl-C and SIGTERM raised only where Python code of ours, not numba's, is running.

Python runs a signal handler between two bytecodes of the main thread, wherever that is.
While numba loads a kernel from its cache, that can be inside a ctypes callback of
llvmlite: an exception raised there is printed as "Exception ignored" and lost, the
callback leaves its buffer unset and the process dies of a segmentation fault, with no
exit status of ours and no clean-up of the output in progress. So the handlers here look
at the interrupted stack first: inside numba or llvmlite they do not raise, they send the
same signal again a moment later, until the compilation is over; elsewhere they raise
:class:`KeyboardInterrupt` (SIGINT) or :class:`Terminated` (SIGTERM), which unwind like
Ctrl-C through every ``atomic_file``, so no partial output is left.
"""

from __future__ import annotations

import os
import signal

TYPE_CHECKING = False  # typing itself is not imported: see odokit/__init__.py
if TYPE_CHECKING:
    from collections.abc import Callable
    from types import FrameType

__all__ = ["Terminated", "install"]

# a signal arriving inside these packages is sent again after this delay (seconds)
RETRY_DELAY = 0.02
_UNSAFE = ("numba", "llvmlite")


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is, so that it unwinds like Ctrl-C: every
    ``atomic_file``/``atomic_dir`` removes its temporary and no partial output is left."""


def in_compiler(frame: FrameType | None) -> bool:
    """Whether any frame of the stack ending at ``frame`` runs code of numba or llvmlite."""
    while frame is not None:
        name = frame.f_globals.get("__name__", "")
        if isinstance(name, str) and name.split(".", 1)[0] in _UNSAFE:
            return True
        frame = frame.f_back
    return False


def _resend(signum: int) -> None:
    import threading  # only when it is needed: ``odokit --help`` stays fast

    timer = threading.Timer(RETRY_DELAY, os.kill, (os.getpid(), signum))
    timer.daemon = True
    timer.start()


def _handler(signum: int, frame: FrameType | None) -> None:
    if in_compiler(frame):
        _resend(signum)
        return
    raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt


def install() -> Callable[[], None]:
    """Install the handlers for SIGINT and SIGTERM; returns the function restoring the
    earlier ones. Outside the main thread nothing is installed (Python refuses it)."""
    previous: dict[int, object] = {}
    for signum in (signal.SIGINT, signal.SIGTERM):
        try:
            previous[signum] = signal.signal(signum, _handler)
        except ValueError:  # not the main thread: leave signals alone
            break

    def restore() -> None:
        for signum, handler in previous.items():
            signal.signal(signum, handler)  # type: ignore[arg-type]

    return restore
