"""Exceptions raised on bad input.

Every message is one line that names the file (or object), the row or column, and the fix. The
command line prints the message and exits with status 2; no traceback is shown unless ``--debug``.
"""

from __future__ import annotations


class FuzzynavError(Exception):
    """Base class of all errors that fuzzynav reports to a user."""


class LogFormatError(FuzzynavError, ValueError):
    """A sensor log or reference table cannot be used as it is (columns, values, units, time)."""


class ScenarioError(FuzzynavError, ValueError):
    """A simulator scenario (segment table, named scenario, grade) is invalid."""


def first_line(exc: BaseException) -> str:
    """The first line of a foreign exception's message (or its type's name), to quote in ours."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__
