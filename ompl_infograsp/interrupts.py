"""Ctrl-C (SIGINT) and SIGTERM stop a command promptly, wherever it is.

Measured (``tests/run/test_interrupts.py``): an exception raised in one of our Python callbacks while
OMPL's C++ code runs (validity checker, ``motionCost``, the roadmap sampler, a termination
condition) unwinds through OMPL back to the Python caller, so a signal that raises is acted on
within one callback, i.e. within milliseconds of planning work. What made Ctrl-C look ignored is
the process's inherited disposition: a command started in the background by a shell inherits
SIGINT as *ignored*, and Python then leaves it ignored; SIGTERM's default kills the process without
unwinding, which leaves temporary folders behind. :func:`install` (called by the command line)
therefore sets both signals to raise :class:`Interrupted`, which unwinds normally: temporary
output folders are removed on the way out, worker processes are stopped, logs stay valid.
"""

from __future__ import annotations

import signal
import sys
from types import FrameType

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """A SIGINT or SIGTERM; ``signum`` says which (the command exits with 128 + signum)."""

    def __init__(self, signum: int = signal.SIGINT) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


#: The signal raised as :class:`Interrupted` and not yet acted on (:func:`clear`): a handler can
#: run inside a weakref callback or a ``__del__`` (garbage collection), where Python swallows the
#: exception ("Exception ignored in ...") and the command went on; :func:`check` raises it again.
_pending: int | None = None


def _raise(signum: int, frame: FrameType | None) -> None:
    global _pending
    _pending = int(signum)
    raise Interrupted(signum)


def _raise_once(signum: int, frame: FrameType | None) -> None:
    for sig in SIGNALS:                 # a second signal must not cut the unwinding short
        signal.signal(sig, signal.SIG_IGN)
    _raise(signum, frame)


def check() -> None:
    """Raise :class:`Interrupted` if a signal arrived whose exception was swallowed (module
    ``_pending``). Called before anything is published: a Ctrl-C during a garbage collection in
    the result writing let ``plan`` publish and exit 0."""
    if _pending is not None:
        raise Interrupted(_pending)


def clear() -> None:
    """The pending signal was acted on (the command is stopping)."""
    global _pending
    _pending = None


def _unraisable(hook):  # type: ignore[no-untyped-def]
    def quiet(info):  # type: ignore[no-untyped-def]
        if isinstance(info.exc_value, Interrupted):
            return                      # swallowed by Python: check() raises it again
        hook(info)
    quiet.ompl_infograsp = True
    return quiet


def install(once: bool = False) -> None:
    """SIGINT and SIGTERM raise :class:`Interrupted` in this process (the command line's rule).
    ``once``: after the first, both are ignored (a job process: a terminal's Ctrl-C reaches it
    and its parent's SIGTERM follows; the second must not interrupt the first's clean-up)."""
    for sig in SIGNALS:
        signal.signal(sig, _raise_once if once else _raise)
    if not getattr(sys.unraisablehook, "ompl_infograsp", False):
        sys.unraisablehook = _unraisable(sys.unraisablehook)


def exit_code(exc: KeyboardInterrupt) -> int:
    """The conventional exit status of a command stopped by ``exc`` (130 for SIGINT, 143 for TERM)."""
    return 128 + (exc.signum if isinstance(exc, Interrupted) else int(signal.SIGINT))
