"""Ctrl-C, raised only where it can be: in uavnav's own code, while a command runs.

Python raises KeyboardInterrupt at whatever bytecode runs when SIGINT arrives. Two places lose
or break it: a garbage-collector callback (JAX registers one; Python prints "Exception ignored"
and the run goes on to its end), and JAX's own code (a compile unwound half-way left XLA in a
state that crashed the interpreter's exit, exit 139, about one time in three when Ctrl-C came
during a run's first compile). There the handler sends the signal again a moment later, until
it lands in uavnav's code. Other places swallow it too (a weakref callback or a ``__del__`` that
the collector runs; Python prints "Exception ignored" for those as well), so every
KeyboardInterrupt the handler raises is also checked: unless :func:`armed` has seen it a moment
later, the signal is sent again. Before :func:`armed` (the console script still importing its
modules) a Ctrl-C is kept and raised as the command starts.
"""

from __future__ import annotations

import contextlib
import gc
import signal
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from types import FrameType

#: Seconds after which a Ctrl-C that landed where it cannot be raised is raised again.
RETRY_S = 0.05

_armed = 0
_early = False
_pending = False
_delivered = True
"""Whether the last KeyboardInterrupt the handler raised reached :func:`armed`."""


def _waits(frame: FrameType | None) -> bool:
    """Whether a KeyboardInterrupt raised in ``frame`` would be lost (a gc callback) or unsafe
    (JAX's code, tracing, lowering or compiling)."""
    callbacks = {getattr(cb, "__code__", None) for cb in gc.callbacks}
    roots = tuple(
        str(Path(module.__file__).parent)
        for module in (sys.modules.get("jax"), sys.modules.get("jaxlib"))
        if module is not None and getattr(module, "__file__", None)
    )
    while frame is not None:
        if frame.f_code in callbacks or (roots and frame.f_code.co_filename.startswith(roots)):
            return True
        frame = frame.f_back
    return False


def handler(signum: int, frame: FrameType | None) -> None:
    """SIGINT: KeyboardInterrupt in uavnav's code; the same signal again a moment later where
    it would be lost or unsafe; kept for :func:`armed` while the console script starts."""
    global _pending, _delivered
    if _armed == 0 and _early:
        _pending = True
        return
    if _waits(frame):
        _later(signal.raise_signal, signal.SIGINT)
        return
    _delivered = False
    _later(_unless_delivered)
    raise KeyboardInterrupt


def _later(call: object, *args: object) -> None:
    timer = threading.Timer(RETRY_S, call, args)  # type: ignore[arg-type]
    timer.daemon = True  # never holds an exiting interpreter
    timer.start()


def _unless_delivered() -> None:
    """The signal again when the last KeyboardInterrupt was swallowed on its way out."""
    if _armed and not _delivered:
        signal.raise_signal(signal.SIGINT)


def install_early() -> None:
    """:func:`handler` from the console script's first import on, where Python's own handler
    is (a shell that ignores SIGINT for background jobs keeps it ignored)."""
    global _early
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        _early = True
        signal.signal(signal.SIGINT, handler)


@contextlib.contextmanager
def armed() -> Iterator[None]:
    """:func:`handler` while a command runs (where Python's own handler was, in the main
    thread); a Ctrl-C kept since the console script started is raised on entry."""
    global _armed, _pending, _delivered
    main = threading.current_thread() is threading.main_thread()
    before = signal.getsignal(signal.SIGINT)
    ours = main and before in (signal.default_int_handler, handler)
    if ours:
        signal.signal(signal.SIGINT, handler)
        _armed += 1
    try:
        if ours and _pending:
            _pending = False
            raise KeyboardInterrupt
        yield
    except KeyboardInterrupt:
        _delivered = True
        raise
    finally:
        if ours:
            _armed -= 1
            if _armed == 0 and not _early:
                signal.signal(signal.SIGINT, before)
