"""The rths exception hierarchy: each message names the field, what was expected and what was found."""

import os
from collections.abc import Iterable


class RthsError(Exception):
    """Base class of every error rths raises on purpose."""


class ConfigError(RthsError, ValueError):
    """A configuration that cannot be run.

    ``issues`` is a list of ``(location, message)`` pairs; ``location`` is ``FILE:LINE: dotted.path``
    where the line is known. All problems of one file are collected before raising.
    """

    def __init__(self, issues: Iterable[tuple[str | None, str]]) -> None:
        self.issues = list(issues)
        super().__init__("\n".join(f"{loc}: {msg}" if loc else msg for loc, msg in self.issues))


class InputFileError(RthsError, ValueError):
    """A data file (signal, record) that is missing or malformed; names the file and line."""

    def __init__(self, path: str | os.PathLike[str], message: str, line: int | None = None) -> None:
        self.path = str(path)
        self.line = line
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


class OutputError(RthsError, OSError):
    """A results folder that cannot be used (a file, or not writable); names the path."""

    def __init__(self, path: str | os.PathLike[str], message: str) -> None:
        self.path = str(path)
        super().__init__(f"{self.path}: {message}")
