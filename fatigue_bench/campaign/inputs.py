"""Profiles as every command reads them: the schema, then the checks of every layer.

The profile layer validates the file; the plant, the references and the controller each
say what they cannot run. None of these loads numba: validating a profile is quick.
"""

from __future__ import annotations

from pathlib import Path

from ..profile.loader import apply_overrides, load_profile
from ..profile.schema import Profile
from .assembly import CHECKS


def load_checked(spec: str | Path) -> Profile:
    """A profile file or bundled name, validated and checked (InputError otherwise)."""
    return load_profile(spec, CHECKS)


def apply_checked(profile: Profile, overrides: dict, label: str) -> Profile:
    """``profile`` with dotted keys changed, validated and checked like a file."""
    return apply_overrides(profile, overrides, label, CHECKS)


def load_for_run(
    spec: str, settings: dict, cycles: int | None = None, seed: int | None = None
) -> Profile:
    """The profile of a run: the file, then ``--set`` keys, then ``--cycles`` and ``--seed``,
    each validated (a number of cycles beyond the profile's limit is refused the same way)."""
    prof = load_checked(spec)
    overrides = dict(settings)
    if cycles is not None:
        overrides["campaign.cycles"] = cycles
    if seed is not None:
        overrides["campaign.seed"] = seed
    if not overrides:
        return prof
    label = "--set" if settings else ("--cycles" if cycles is not None else "--seed")
    return apply_checked(prof, overrides, label)
