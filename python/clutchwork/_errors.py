"""The exceptions clutchwork raises. Their text is what the command line prints after
``error:``: a fault in a model file names the file, line and column (with the line and a
caret under the place), a failed run names the time and the components involved."""

from __future__ import annotations

from typing import Optional


class Error(Exception):
    """The base of clutchwork's errors.

    Attributes ``file``, ``line`` and ``column`` give the place in a model file at fault,
    where there is one (else ``None``).
    """

    def __init__(
        self,
        message: str,
        file: Optional[str] = None,
        line: Optional[int] = None,
        column: Optional[int] = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.file = file
        self.line = line
        self.column = column

    def __reduce__(self):  # keeps the place when pickled (from a Dask worker)
        return (type(self), (self.message, self.file, self.line, self.column))


class ModelError(Error):
    """A model file, or a model built in Python, is wrong: it does not read, build or
    compile."""


class ArgumentError(Error, ValueError):
    """An argument is wrong: a name the model does not have (with the nearest one), a
    value out of range, an unknown option or a malformed metric."""


class SimulationError(Error):
    """A run failed (the integrator, an event iteration that does not settle, a Zeno
    point, ...) or raised an internal error."""
