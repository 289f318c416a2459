"""Exceptions raised by routekit on bad input.

Every error that comes from a file a user gave us names the file, the line (or
map element) and what is wrong, so the command line can print it as
``routekit: error: FILE:LINE: problem`` without a traceback.
"""

from __future__ import annotations

__all__ = [
    "RoutekitError",
    "CorpusError",
    "MapError",
    "ModelError",
    "DataDirError",
    "UnknownLabelError",
    "ParameterError",
    "UsageError",
    "TemplateError",
    "TaskError",
    "RoutekitWarning",
]


class RoutekitError(Exception):
    """Base class of every error routekit raises on bad input.

    Parameters
    ----------
    problem : str
        What is wrong, in a few words.
    path : str or os.PathLike, optional
        The file the problem is in.
    line : int, optional
        1-based line number in ``path``.
    element : str, optional
        The map element, JSON field or XML node at fault when there is no line.
    """

    def __init__(self, problem: str, *, path=None, line: int | None = None, element: str | None = None):
        self.problem = problem
        self.path = None if path is None else str(path)
        self.line = line
        self.element = element
        super().__init__(self.location_message())

    def location_message(self) -> str:
        where = self.path or ""
        if self.line is not None:
            where = f"{where}:{self.line}"
        if self.element is not None:
            where = f"{where}: {self.element}" if where else self.element
        return f"{where}: {self.problem}" if where else self.problem


class CorpusError(RoutekitError):
    """A corpus file is malformed (bad JSON, bad BIO, length mismatch, unknown map...)."""


class MapError(RoutekitError):
    """A map file is malformed (dangling edge, duplicate id, door off any hallway...)."""


class ModelError(RoutekitError):
    """A saved model file is missing, truncated, foreign or tampered with."""


class DataDirError(RoutekitError):
    """A data directory (SAIL, Stata, CoNLL) is missing or laid out differently."""


class UnknownLabelError(RoutekitError, ValueError):
    """An action label outside the inventory was given to ``go`` or found in a corpus."""


class ParameterError(RoutekitError, ValueError):
    """A parameter value that cannot work (too few folds, an unknown algorithm, configuration or protocol...).

    The message names the bad value and the valid ones; raised by the library before any work starts. The command
    line prints it as one line and exits with status 2, as for its own :class:`UsageError`.
    """


class UsageError(ParameterError):
    """A command line that cannot work (an option combination, a missing argument); raised by the CLI modules only,
    which exit with status 2."""


class TemplateError(RoutekitError, ValueError):
    """A feature template line that does not parse; names the template file (if any) and line."""


class TaskError(RoutekitError):
    """A parallel task (a fold, a map, a split...) failed; ``element`` names the unit, e.g. ``cv: fold 3/6``."""


class RoutekitWarning(UserWarning):
    """Base class of the warnings routekit emits on odd but readable input; the message names the file and line.

    The command line prints each as one line, ``routekit: warning: MESSAGE``.
    """
