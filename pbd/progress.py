"""The package's one progress display (execution, video, batch), built on tqdm.

* On a terminal: a tqdm bar redrawn in place at most every ``min_interval`` seconds.
* Elsewhere (a log file, a pipe, CI): no carriage returns; one full line every ``log_interval``
  seconds and a last line when the work ends, so a log reads like ``execute  40%|... 19.4/48.6 s``.

Positions are absolute (``update(done)``), clamped to ``[0, total]``: the percentage never passes
100 % and the time left is never negative. ``close()`` after the work finished shows 100 %.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress", "ProgressBar"]


def _is_tty(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


class Progress:
    """Progress of ``total`` units of work (simulated seconds, frames, items).

    Parameters
    ----------
    total : float
        Amount of work; values ≤ 0 count as already done.
    label : str
        Text before the bar.
    enabled : bool
        ``False`` makes every call a no-op.
    stream : file, optional
        Default ``sys.stderr``.
    unit : str
        Unit of ``total`` in the display (``"s"`` simulated seconds, ``"item"``).
    min_interval : float
        Shortest time between redraws on a terminal [s].
    log_interval : float
        Time between printed lines when the stream is not a terminal [s].
    decimals : int
        Decimals of the amounts shown (0 for counts).
    tty : bool, optional
        Force terminal (True) or line (False) mode; default: ``stream.isatty()``.
    """

    def __init__(
        self,
        total: float,
        label: str = "",
        *,
        enabled: bool = True,
        stream: TextIO | None = None,
        unit: str = "s",
        min_interval: float = 0.25,
        log_interval: float = 5.0,
        decimals: int = 2,
        tty: bool | None = None,
    ) -> None:
        self.total = max(float(total), 0.0)
        self.label = label.rstrip()
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.unit = unit
        self.tty = _is_tty(self.stream) if tty is None else bool(tty)
        self.log_interval = float(log_interval)
        self._format = (
            "{desc} {percentage:3.0f}%|{bar}| "
            + f"{{n:.{int(decimals)}f}}/{{total:.{int(decimals)}f}} {{unit}} "
            + "[{elapsed}<{remaining}, {rate_fmt}]{postfix}"
        )
        self.done = 0.0
        self.note = ""
        self._t0 = time.perf_counter()
        self._last_line = self._t0
        self._closed = False
        self._bar = None
        if enabled and self.tty:
            from tqdm import tqdm

            self._bar = tqdm(
                total=self.total,
                desc=self.label,
                file=self.stream,
                unit=unit,
                mininterval=min_interval,
                leave=True,
                dynamic_ncols=True,
                bar_format=self._format,
            )

    def _clamp(self, done: float) -> float:
        return min(max(float(done), 0.0), self.total)

    def line(self) -> str:
        """The current state as one line (what the non-terminal mode prints)."""
        from tqdm import tqdm

        elapsed = time.perf_counter() - self._t0
        text = tqdm.format_meter(
            self.done,
            self.total if self.total > 0 else None,
            elapsed,
            ncols=80,
            prefix=self.label,
            unit=self.unit,
            postfix=self.note or None,
            bar_format=self._format if self.total > 0 else None,
            ascii=True,
        )
        return text.replace("\r", "").rstrip()

    def update(self, done: float, *, note: str | None = None, force: bool = False) -> None:
        """Set the amount of work done (absolute); ``note`` is shown after the figures."""
        if not self.enabled or self._closed:
            return
        self.done = self._clamp(done)
        if note is not None:
            self.note = note
        if self._bar is not None:
            if note is not None:
                self._bar.set_postfix_str(note, refresh=False)
            self._bar.update(self.done - self._bar.n)
            if force:
                self._bar.refresh()
            return
        now = time.perf_counter()
        if force or now - self._last_line >= self.log_interval:
            self._last_line = now
            self.stream.write(self.line() + "\n")
            self.stream.flush()

    def close(self, done: float | None = None, *, note: str = "", finished: bool | None = None) -> None:
        """Last display and newline. ``finished`` (default: no ``note``) shows the work as complete."""
        if not self.enabled or self._closed:
            return
        if done is not None:
            self.done = self._clamp(done)
        if finished if finished is not None else not note:
            self.done = self.total
        if note:
            self.note = note
        if self._bar is not None:
            if note:
                self._bar.set_postfix_str(note, refresh=False)
            self._bar.update(self.done - self._bar.n)
            self._bar.close()
        else:
            self.stream.write(self.line() + "\n")
            self.stream.flush()
        self._closed = True

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, exc_type: object, *_: object) -> None:
        self.close(note="interrupted" if exc_type is not None else "")


ProgressBar = Progress
"""The name the execution and batch code used before the one component."""
