"""Progress output: a live line on a terminal, whole lines without carriage returns anywhere else."""

from __future__ import annotations

import io

from copulacov.console import StatusLine, progress_bar


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_in_a_file_writes_whole_lines() -> None:
    log = io.StringIO()
    bar = progress_bar(total=3, desc="sweep", file=log)
    for _ in range(3):
        bar.update(1)
    bar.close()
    text = log.getvalue()
    assert "\r" not in text and "\x1b" not in text
    assert text.endswith("\n") and "3/3" in text.splitlines()[-1]


def test_progress_bar_on_a_terminal_redraws_in_place() -> None:
    screen = Terminal()
    bar = progress_bar(total=2, desc="sweep", file=screen, mininterval=0)
    bar.update(2)
    bar.close()
    assert "\r" in screen.getvalue()


def test_disabled_progress_bar_prints_nothing() -> None:
    log = io.StringIO()
    bar = progress_bar(total=2, file=log, disable=True)
    bar.update(2)
    bar.close()
    assert log.getvalue() == ""


def test_status_line_plain_lines_and_terminal_redraws() -> None:
    log = io.StringIO()
    line = StatusLine(log, plain_interval_s=0.0)
    line.print("header")
    line.update("t = 1 s")
    line.update("t = 2 s")
    line.update("t = 2 s", force=True)  # the closing update of a line already printed
    line.close()
    assert log.getvalue() == "header\nt = 1 s\nt = 2 s\n"
    screen = Terminal()
    live = StatusLine(screen, terminal_interval_s=0.0)
    live.update("t = 1 s")
    live.update("t = 2 s")
    live.close()
    assert screen.getvalue() == "\rt = 1 s\rt = 2 s\n"
    quiet = io.StringIO()
    off = StatusLine(quiet, enabled=False)
    off.print("header")
    off.update("t = 1 s", force=True)
    off.close()
    assert quiet.getvalue() == ""
