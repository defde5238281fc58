"""The one error type for bad user input.

Anything a user hands to wheeltherm (a session CSV, a CAN log, a car or
parameter file) that cannot be used raises :class:`WheelthermError` naming
the file, the 1-based line (when the format has lines) and the field; the CLI
prints it as a single ``path:line: field: message`` line and exits with 2.
Programming errors are not WheelthermErrors and are never caught.
"""

from __future__ import annotations

import os


class WheelthermError(Exception):
    """Bad input: which file, which line (or None), which field (or None), what."""

    def __init__(
        self,
        path: str | os.PathLike[str] | None,
        line: int | None,
        field: str | None,
        message: str,
    ) -> None:
        self.path = os.fspath(path) if path is not None else None
        self.line = line
        self.field = field
        self.message = message
        super().__init__(str(self))

    def __reduce__(self) -> tuple[type, tuple[str | None, int | None, str | None, str]]:
        # pickled whole (to cross a process boundary), not as str(self) alone
        return (type(self), (self.path, self.line, self.field, self.message))

    def __str__(self) -> str:
        where = self.path if self.path is not None else "<input>"
        if self.line is not None:
            where = f"{where}:{self.line}"
        if self.field is not None:
            return f"{where}: {self.field}: {self.message}"
        return f"{where}: {self.message}"
