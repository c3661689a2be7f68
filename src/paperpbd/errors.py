"""The package's error classes.

Every error a user can cause is a ``PaperpbdError``; the CLI prints its message
as one line and exits non-zero.  Messages name the file, key or element at fault.
"""


class PaperpbdError(Exception):
    """Base class of every error paperpbd raises on purpose."""


class PatternError(PaperpbdError):
    """A pattern file or pattern array is unusable (unreadable, degenerate, non-manifold...)."""


class SceneError(PaperpbdError):
    """A scene file is malformed: unknown key, wrong type, bad vertex reference..."""


class SolverError(PaperpbdError):
    """The simulation cannot proceed (e.g. non-finite positions were detected)."""
