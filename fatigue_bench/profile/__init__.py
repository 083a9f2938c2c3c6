"""Test profiles: schema, loading with ``extends``, precise errors, physical checks.

The names are loaded on first use (PEP 562): ``from fatigue_bench.profile.errors import
InputError`` costs no pydantic schema, so that ``--help`` starts at once.
"""

from __future__ import annotations

import importlib

_HOMES = {
    "InputError": "errors",
    "Problem": "errors",
    "Profile": "schema",
    "bundled_profiles": "loader",
    "dump_profile": "dump",
    "load_profile": "loader",
    "locate": "loader",
}

__all__ = sorted(_HOMES)


def __getattr__(name: str):
    if name in _HOMES:
        return getattr(importlib.import_module(f".{_HOMES[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
