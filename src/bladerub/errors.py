"""Errors that the CLI turns into one clear line and an exit code instead of a traceback."""

import reprlib

SHOWN_CHARACTERS = 200     # of a value or field echoed in a message: a line, not a megabyte


def shown(value, limit: int = SHOWN_CHARACTERS) -> str:
    """repr(value) cut to ``limit`` characters, saying how long it was; a table nested too deeply for repr
    is shown a few levels deep."""
    try:
        text = repr(value)
    except RecursionError:
        short = reprlib.Repr()
        short.maxlevel, short.maxstring, short.maxother = 3, 60, 60
        return short.repr(value) + " (nested too deeply to show)"
    return _cut(text, limit)


def _cut(text: str, limit: int = SHOWN_CHARACTERS) -> str:
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text):,} characters)"


class BladerubError(Exception):
    """Base of the errors a user can cause and fix."""

    exit_code = 2


class ConfigError(BladerubError, ValueError):
    """A field of a system or case description is missing, malformed or out of range."""

    def __init__(self, field: str, value, expected: str):
        self.field = field
        self.value = value
        self.expected = expected
        echoed = "" if value is None else f" = {shown(value)}"
        super().__init__(f"{_cut(str(field))}{echoed}: expected {expected}")

    def __reduce__(self):      # pickled as its three parts: a refusal on a Dask worker reaches the client whole
        return type(self), (self.field, self.value, self.expected)


class IntegrationError(RuntimeError):
    """A run that cannot go on, at time ``t`` and step ``step`` (the CLI exits with 3)."""

    def __init__(self, message: str, step: int, t: float):
        super().__init__(message)
        self.step, self.t = step, t


class ContactIterationError(IntegrationError):
    """The contact force did not converge within a step."""


class Diverged(IntegrationError):
    """The solution became non-finite or left the bound on |q| (``finite``: the latter, with a finite state)."""

    def __init__(self, message: str, step: int, t: float, finite: bool = False):
        super().__init__(message, step, t)
        self.finite = finite


class StorageError(BladerubError, OSError):
    """A run's files could not be written (a full disk, a vanished folder); what was saved before is intact."""

    exit_code = 4


class ClusterLost(BladerubError):
    """The Dask scheduler went away during a study; the points finished before are saved and a rerun computes the rest."""

    exit_code = 5
