"""What the command-line tests share: the one line a refused command writes to stderr."""

from __future__ import annotations


def one_error_line(capsys, *needles: str) -> str:
    """The single stderr line of a refused ``masmpc`` command (``masmpc <verb>: error: ...``), checked to hold
    every ``needle``; no traceback and no usage block around it."""
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err  # one line, no traceback, no usage block
    assert lines[0].startswith("masmpc") and ": error: " in lines[0], err
    for n in needles:
        assert n in lines[0], err
    return lines[0]
