"""The physics checks of a profile, all in one round with the schema's.

A profile whose schema fails cannot be built, so its physics (the stroke, the supply, the
references) would only be checked once the schema's problems are fixed: a user would fix
one list, then meet a second. :func:`checks_despite` runs them anyway, on the profile
with each key the schema refused left at its default, and keeps only the problems that
do not touch a refused key (their values are not the user's).
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence

from pydantic import ValidationError

from .checks import check_campaign
from .schema import Profile

#: a layer's check: (dotted key, message) for every problem it finds
Check = Callable[[Profile], list[tuple[str, str]]]


def run_checks(profile: Profile, checks: Sequence[Check]) -> list[tuple[str, str]]:
    out = []
    for check in checks:
        out += check(profile)
    return out


def validated(
    data: dict, checks: Sequence[Check]
) -> tuple[Profile | None, ValidationError | None, list[tuple[str, str]]]:
    """``data`` as a profile (None where the schema refuses it: the error), and what the
    campaign's and ``checks`` find, in the same round either way."""
    checks = (check_campaign, *checks)
    try:
        profile = Profile.model_validate(data)
    except ValidationError as exc:
        return None, exc, checks_despite(data, exc, checks)
    return profile, None, run_checks(profile, checks)


def checks_despite(
    data: dict, exc: ValidationError, checks: Sequence[Check]
) -> list[tuple[str, str]]:
    """``checks`` on ``data`` with the keys ``exc`` refused left out (at their defaults);
    nothing where that still does not validate (a required key missing, say)."""
    refused = [tuple(str(k) for k in err["loc"]) for err in exc.errors()]
    trimmed = copy.deepcopy(data)
    for loc in refused:
        _drop(trimmed, loc)
    try:
        profile = Profile.model_validate(trimmed)
    except ValidationError:
        return []
    return [(key, msg) for key, msg in run_checks(profile, checks) if not _touches(key, refused)]


def _drop(data: dict, loc: tuple[str, ...]) -> None:
    node = data
    for part in loc[:-1]:
        node = node.get(part) if isinstance(node, dict) else None
        if node is None:
            return
    if isinstance(node, dict):
        node.pop(loc[-1], None)


def _touches(key: str, refused: list[tuple[str, ...]]) -> bool:
    parts = tuple(key.split("."))
    return any(parts[: len(r)] == r or r[: len(parts)] == parts for r in refused)
