"""Holding a SIGTERM unwind back from sections that must not be cut half-way.

``advtest.cli`` turns SIGTERM into an exception raised wherever the main thread is. Raised
inside the standard library's multiprocessing while it starts a worker pool (half-way through a
``multiprocessing.util.Finalize``), it leaves a half-built finalizer whose callback prints a
traceback when it fires later. Code that starts or feeds worker processes runs inside
``deferred()``: a SIGTERM that arrives there is held and raised when the block ends.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

_depth = 0
_pending: BaseException | None = None


def deferring() -> bool:
    """Whether the main thread is inside a ``deferred()`` block."""
    return _depth > 0


def defer(exc: BaseException) -> None:
    """Hold ``exc`` until the outermost ``deferred()`` block ends (the first one held wins)."""
    global _pending
    if _pending is None:
        _pending = exc


def hold() -> None:
    """Start holding interrupts back (``release`` ends it); ``deferred()`` without its cost."""
    global _depth
    _depth += 1


def release() -> None:
    """End one ``hold``; at the outermost, raise the interrupt held meanwhile, if any."""
    global _depth, _pending
    _depth -= 1
    if _depth == 0 and _pending is not None:
        exc, _pending = _pending, None
        raise exc


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Run the block with interrupt exceptions held back; raise the held one at its end."""
    hold()
    try:
        yield
    finally:
        release()
