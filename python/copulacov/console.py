"""Progress on stderr: a live bar or line on a terminal, plain periodic lines in a log file or a pipe.

A terminal gets its line rewritten in place (carriage returns); anything else (``2> run.log``, a pipe, CI)
gets whole lines, at most one per interval, and never a carriage return, so that the file reads line by line.
"""

from __future__ import annotations

import sys
import time
from typing import IO, Any

__all__ = ["StatusLine", "is_terminal", "progress_bar"]

# A plain line at most this often (seconds) where the stream is no terminal.
PLAIN_INTERVAL_S = 5.0
# A terminal's line is redrawn at most this often.
TERMINAL_INTERVAL_S = 0.5


def is_terminal(stream: IO[str]) -> bool:
    """Whether ``stream`` is an interactive terminal (where a line may be redrawn in place)."""
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


class _PlainLines:
    """A file for tqdm that turns each redraw of its bar into one whole line (no carriage return)."""

    def __init__(self, stream: IO[str]) -> None:
        self.stream = stream

    def write(self, text: str) -> int:
        line = text.replace("\x1b[A", "").strip("\r\n ")
        if line:
            self.stream.write(line + "\n")
        return len(text)

    def flush(self) -> None:
        self.stream.flush()


def progress_bar(*, file: IO[str] | None = None, disable: bool = False, **options: Any) -> Any:
    """A tqdm bar on ``file`` (default stderr) with tqdm's ``options``: redrawn in place on a terminal, else one
    plain line at most every :data:`PLAIN_INTERVAL_S` seconds (and one at the end)."""
    from tqdm import tqdm

    stream = file if file is not None else sys.stderr
    if not disable and not is_terminal(stream):
        options.update(
            file=_PlainLines(stream),
            mininterval=max(float(options.get("mininterval", 0.0)), PLAIN_INTERVAL_S),
            ascii=True,
            dynamic_ncols=False,
            ncols=100,
        )
        return tqdm(disable=disable, **options)
    return tqdm(file=stream, disable=disable, **options)


class StatusLine:
    """A one-line status on ``stream`` (default stderr): :meth:`update` redraws it in place on a terminal at most
    every ``terminal_interval_s``, and elsewhere prints it as a plain line at most every ``plain_interval_s``.
    Disabled, it prints nothing."""

    def __init__(
        self,
        stream: IO[str] | None = None,
        enabled: bool = True,
        plain_interval_s: float = PLAIN_INTERVAL_S,
        terminal_interval_s: float = TERMINAL_INTERVAL_S,
    ) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.terminal = is_terminal(self.stream)
        self.interval_s = terminal_interval_s if self.terminal else plain_interval_s
        self._next = time.monotonic() + (0.0 if self.terminal else plain_interval_s)
        self._drawn = 0  # characters of the line on screen (terminal)
        self._last = ""

    def print(self, text: str) -> None:
        """A line of its own (a header), above the status line."""
        if not self.enabled:
            return
        self._clear()
        self.stream.write(text + "\n")
        self.stream.flush()

    def update(self, text: str, force: bool = False) -> None:
        """Shows ``text`` as the current status, if its interval has passed (or ``force``)."""
        now = time.monotonic()
        if not self.enabled or (now < self._next and not force):
            return
        if force and not self.terminal and text == self._last:
            return  # the closing update of a line printed already
        self._next = now + self.interval_s
        self._last = text
        if self.terminal:
            self.stream.write("\r" + text.ljust(self._drawn))
            self._drawn = len(text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def _clear(self) -> None:
        if self.terminal and self._drawn:
            self.stream.write("\r" + " " * self._drawn + "\r")
            self._drawn = 0

    def close(self) -> None:
        """Ends the status line (a terminal's cursor moves to the next line)."""
        if self.enabled and self.terminal and self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = 0
