"""Errors that flexsid raises for bad input or failed numerics.

Every error carries the file and the field it is about, so the command line can print one line
(``paper_beam.toml: section.area must be > 0, got -0.0006``) and exit with the documented code:
1 invalid input or failed check, 2 usage, 3 numerical failure.
"""

from __future__ import annotations


class FlexsidError(Exception):
    """Base class: a message for the user, with optional file and field."""

    exit_code = 1

    def __init__(self, message: str, *, file: str | None = None, field: str | None = None):
        self.message = message
        self.file = None if file is None else str(file)
        self.field = field
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = ""
        if self.file:
            import os

            where = os.path.basename(self.file) + ": "
        if self.field:
            return f"{where}{self.field} {self.message}"
        return f"{where}{self.message}"


class InputError(FlexsidError):
    """Invalid input: a file, field or value that does not meet the schema (exit code 1)."""

    exit_code = 1


class UsageError(FlexsidError):
    """Wrong use of the command line (exit code 2)."""

    exit_code = 2


class NumericalError(FlexsidError):
    """A computation that failed: singular matrix, no convergence, NaN (exit code 3)."""

    exit_code = 3
