"""What every profile section is made of: a strict frozen model and documented fields."""

from __future__ import annotations

import re

from pydantic import BaseModel, ConfigDict, Field


class Section(BaseModel):
    """Base of every profile section: frozen, no unknown keys."""

    model_config = ConfigDict(
        extra="forbid", frozen=True, validate_default=True, allow_inf_nan=False
    )


NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+-]{0,63}")


def printable(v: str) -> str:
    """``v`` if it has no control characters (they would reach a terminal or a path)."""
    if any(ord(ch) < 32 or 127 <= ord(ch) < 160 for ch in v):
        raise ValueError("contains control characters (escape sequences, newlines, tabs)")
    return v


def _f(default, description: str, **limits):
    return Field(default, description=description, **limits)
