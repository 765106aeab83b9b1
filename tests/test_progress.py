"""Progress bars draw on a terminal and stay out of piped logs."""

from __future__ import annotations

import io

from gist_sim.progress import progress_bar


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def drawn(stream: io.StringIO, shown: bool = True) -> str:
    for _ in progress_bar(range(3), shown=shown, desc="work", file=stream, mininterval=0):
        pass
    return stream.getvalue()


def test_a_bar_is_drawn_on_a_terminal():
    assert "work" in drawn(Terminal()) and "3/3" in drawn(Terminal())


def test_a_piped_log_gets_no_bar():
    assert drawn(io.StringIO()) == ""


def test_shown_false_switches_a_bar_off_on_a_terminal():
    assert drawn(Terminal(), shown=False) == ""

