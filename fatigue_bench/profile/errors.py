"""Errors a person can act on: file, line, column, field path, what was given, what is valid."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Problem:
    """One thing wrong with an input file.

    ``line`` and ``column`` are 1-based; 0 means the position is unknown
    (for instance a file that cannot be read at all).
    """

    file: str
    message: str
    path: str = ""
    line: int = 0
    column: int = 0

    def where(self) -> str:
        if self.line:
            return f"{self.file}:{self.line}:{self.column}"
        return self.file

    def format(self) -> str:
        field_part = f" field '{self.path}':" if self.path else ""
        return f"{self.where()}:{field_part} {self.message}"


@dataclass
class InputError(Exception):
    """Bad input (profile, option or file). The CLI prints it and exits with code 2."""

    problems: list[Problem] = field(default_factory=list)

    def __str__(self) -> str:
        return "\n".join(p.format() for p in self.problems)

    @classmethod
    def single(
        cls, file: str, message: str, path: str = "", line: int = 0, column: int = 0
    ) -> InputError:
        return cls([Problem(file, message, path, line, column)])
