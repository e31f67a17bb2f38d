"""Progress reporting that suits both a terminal and a CI log.

On a terminal, :func:`progress_bar` returns a tqdm bar (carriage-return updates in place). When
the stream is not a terminal (CI, ``> log``, a pipe), it returns a :class:`PlainProgress` that
writes one plain line each time another 10% of the total is done or 30 s have passed since the
last line, with the rate and the ETA, and never a carriage return: a 200-episode run writes
about a dozen lines instead of hundreds of in-place updates.

Set ``ADVTEST_PROGRESS=plain`` (or ``tty``) to force one style, ``off`` to silence it.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from typing import Any, TextIO

# tqdm only when a progress bar is shown.

#: A plain line is written whenever this fraction of the total has been completed ...
PLAIN_FRACTION = 0.10
#: ... or this many seconds have passed since the last line.
PLAIN_INTERVAL_S = 30.0


def _format_duration(seconds: float) -> str:
    seconds = max(0.0, seconds)
    if seconds < 60:
        return f"{seconds:.0f}s"
    minutes, sec = divmod(int(round(seconds)), 60)
    if minutes < 60:
        return f"{minutes}m{sec:02d}s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours}h{minutes:02d}m"


class PlainProgress:
    """A tqdm-like progress counter writing plain, newline-terminated lines.

    Only the subset of tqdm's interface the harness uses: ``update``, ``set_postfix``,
    ``close`` and use as a context manager.

    Args:
        total: Units to do (None or 0: unknown; a line every ``interval_s`` only).
        initial: Units already done (a resumed run); the rate counts only new units.
        desc: Label at the start of each line.
        unit: Unit name, e.g. ``ep``.
        stream: Where lines go (default ``sys.stderr``).
        fraction: Write a line every this fraction of ``total``.
        interval_s: Write a line at least this often while updates arrive.
        clock: Monotonic clock in seconds (for tests).
    """

    def __init__(self, total: int | None, *, initial: int = 0, desc: str = "",
                 unit: str = "it", stream: TextIO | None = None,
                 fraction: float = PLAIN_FRACTION, interval_s: float = PLAIN_INTERVAL_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.total = int(total) if total else 0
        self.n = int(initial)
        self._initial = int(initial)
        self.desc = desc
        self.unit = unit
        self._stream = stream
        self._fraction = fraction
        self._interval_s = interval_s
        self._clock = clock
        self._start = clock()
        self._last_time = self._start
        self._last_n = self.n
        self._postfix = ""
        self._closed = False
        self.lines_written = 0

    # tqdm's interface --------------------------------------------------------------------

    def update(self, n: int = 1) -> None:
        """Count ``n`` more units done; write a line when a threshold is crossed."""
        self.n += n
        if self._due():
            self._write()

    def set_postfix(self, ordered_dict: dict[str, Any] | None = None, refresh: bool = True,
                    **kwargs: Any) -> None:
        """Text appended to the next lines, e.g. ``success=93.0%`` (shown, not written now)."""
        items = dict(ordered_dict or {}, **kwargs)
        self._postfix = ", ".join(f"{k}={v}" for k, v in items.items())

    def close(self) -> None:
        """Write the final line (if anything was done since the last one)."""
        if self._closed:
            return
        self._closed = True
        if self.n != self._last_n or self.lines_written == 0:
            self._write(final=True)

    def __enter__(self) -> PlainProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # internals ---------------------------------------------------------------------------

    def _due(self) -> bool:
        if self.total and self.n >= self.total:
            # Once at the total; a run that overshoots it (PPO's last rollout) writes no more
            # lines until close().
            return self._last_n < self.total
        now = self._clock()
        if now - self._last_time >= self._interval_s:
            return True
        if self.total:
            step = max(1, int(self.total * self._fraction))
            return self.n // step > self._last_n // step
        return False

    def line(self) -> str:
        """The current progress line (without newline)."""
        now = self._clock()
        elapsed = now - self._start
        done_here = self.n - self._initial
        rate = done_here / elapsed if elapsed > 0 else 0.0
        parts = [f"{self.desc}: " if self.desc else ""]
        if self.total:
            parts.append(f"{self.n}/{self.total} {self.unit} ({100.0 * self.n / self.total:.0f}%)")
        else:
            parts.append(f"{self.n} {self.unit}")
        parts.append(f", {rate:.2f} {self.unit}/s" if rate < 10 else f", {rate:.0f} {self.unit}/s")
        parts.append(f", elapsed {_format_duration(elapsed)}")
        if self.total and self.n < self.total:
            if rate > 0:
                parts.append(f", ETA {_format_duration((self.total - self.n) / rate)}")
            else:
                parts.append(", ETA ?")
        if self._postfix:
            parts.append(f", {self._postfix}")
        return "".join(parts)

    def _write(self, final: bool = False) -> None:
        stream = self._stream if self._stream is not None else sys.stderr
        stream.write(self.line() + "\n")
        stream.flush()
        self.lines_written += 1
        self._last_time = self._clock()
        self._last_n = self.n


class _Silent:
    """A progress object that does nothing (``disable=True``)."""

    n = 0

    def update(self, n: int = 1) -> None:  # noqa: D102 - tqdm's interface
        self.n += n

    def set_postfix(self, *args: Any, **kwargs: Any) -> None:  # noqa: D102
        return None

    def close(self) -> None:  # noqa: D102
        return None

    def __enter__(self) -> _Silent:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


def is_terminal(stream: TextIO | None = None) -> bool:
    """Whether ``stream`` (default ``sys.stderr``) is an interactive terminal."""
    stream = stream if stream is not None else sys.stderr
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # a closed or fake stream
        return False


def progress_bar(total: int | None, *, initial: int = 0, desc: str = "", unit: str = "it",
                 disable: bool = False, stream: TextIO | None = None) -> Any:
    """A progress object with tqdm's ``update``/``set_postfix``/``close``, fitted to the stream.

    Args:
        total: Units to do.
        initial: Units already done (resumed work).
        desc: Label.
        unit: Unit name.
        disable: Return an object that writes nothing.
        stream: Output stream (default ``sys.stderr``, where tqdm writes).

    Returns:
        A tqdm bar on a terminal, a :class:`PlainProgress` elsewhere, or a silent object when
        disabled (or ``ADVTEST_PROGRESS=off``).
    """
    mode = os.environ.get("ADVTEST_PROGRESS", "").strip().lower()
    if disable or mode == "off":
        return _Silent()
    stream = stream if stream is not None else sys.stderr
    if mode == "plain" or (mode != "tty" and not is_terminal(stream)):
        return PlainProgress(total, initial=initial, desc=desc, unit=unit, stream=stream)
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit=unit, file=stream,
                dynamic_ncols=True)
