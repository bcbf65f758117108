"""Typed errors and the validation issue record.

Errors carry the file, line and element so that every message a user sees can be printed as
``FILE:LINE: error: MESSAGE (name_path)`` without a traceback.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum


class MtlxError(Exception):
    """Base of every error the core raises on purpose."""

    def __init__(self, message: str, file: str | None = None, line: int | None = None, name_path: str | None = None):
        super().__init__(message)
        self.message = message
        self.file = file
        self.line = line
        self.name_path = name_path

    def __str__(self) -> str:
        return format_location(self.file, self.line, "error", self.message, self.name_path)


class MtlxParseError(MtlxError):
    """The bytes are not a readable XML document."""


class MtlxSecurityError(MtlxParseError):
    """The document asks for something a safe reader refuses: a DTD, entities, a URL include."""


class MtlxIncludeError(MtlxError):
    """An XInclude could not be resolved, escapes the allowed folders or forms a cycle."""


class MtlxReferenceError(MtlxError):
    """A connection names something that does not exist."""


class MtlxEvalError(MtlxError):
    """A value can't be computed as a constant (an image, an unmodelled node, a cycle)."""


class MtlxUsageError(MtlxError):
    """The caller asked for something that doesn't exist (an unknown path, a bad option)."""


class Severity(StrEnum):
    ERROR = "error"
    WARNING = "warning"
    INFO = "info"


@dataclass(frozen=True)
class Issue:
    """One problem found by reading or validation. Validation collects these and never raises."""

    severity: Severity
    message: str
    file: str | None = None
    line: int | None = None
    name_path: str | None = None
    code: str = ""

    def __str__(self) -> str:
        return format_location(self.file, self.line, self.severity.value, self.message, self.name_path)

    def as_dict(self) -> dict:
        return {
            "severity": self.severity.value,
            "code": self.code,
            "message": self.message,
            "file": self.file,
            "line": self.line,
            "name_path": self.name_path,
        }


def format_location(file: str | None, line: int | None, severity: str, message: str, name_path: str | None) -> str:
    where = file or "<input>"
    if line:
        where = f"{where}:{line}"
    text = f"{where}: {severity}: {message}"
    if name_path:
        text += f" ({name_path})"
    return text
