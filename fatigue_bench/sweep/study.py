"""A study file: a sweep written down once (``fatigue-bench sweep --study FILE``).

Keys: ``profile`` (a file or bundled name), ``cycles``, ``vary`` (dotted profile key:
a list, ``"V1,V2,..."`` or ``"START:STOP:STEP"``; besides the profile's keys, ``profile``
and ``design``: card or identified), ``disperse`` (dotted key: ``"+-X%"``, ``"+-X"`` in
the key's unit, or ``"lognormal(S)"``), ``samples``, ``metric``, ``seed``. A wrong one is
reported like a wrong profile: file, line and column, the field, what was given and what
is valid.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    ValidationError,
)

from ..profile.errors import InputError, Problem
from ..profile.loader import _mark_for
from ..profile.yaml_source import load
from .values import check_arm, parse_dispersion, parse_values

Scalar = StrictBool | StrictInt | StrictFloat | str


class Study(BaseModel):
    model_config = ConfigDict(extra="forbid")

    profile: str | None = Field(None, description="the base profile: a file or a bundled name")
    cycles: int | None = Field(None, ge=1, description="cycles per variant")
    vary: dict[str, list[Scalar] | Scalar] = Field(
        default_factory=dict,
        description="dotted profile key: a list, 'V1,V2,...' or 'START:STOP:STEP'",
    )
    disperse: dict[str, str] = Field(
        default_factory=dict,
        description="dotted profile key: '+-X%', '+-X' (in the key's unit) or "
        "'lognormal(S)', e.g. '+-5%'",
    )
    samples: int = Field(1, ge=1, description="random variants per grid point")
    metric: str | None = Field(None, description="the statistic of interest")
    seed: int | None = Field(None, ge=0, description="the dispersion's seed")


def load_study(path: Path) -> tuple[Study, dict[str, list], dict[str, float]]:
    """The study, its grid (key -> values) and its dispersions (key -> fraction)."""
    data, marks = load(path)
    label = str(path)
    try:
        study = Study.model_validate(data)
    except ValidationError as exc:
        problems = []
        for err in exc.errors():
            loc = tuple(err["loc"])
            file, line, col = _mark_for(marks, loc, label)
            head = loc[0] if loc else ""
            if err["type"] == "extra_forbidden":
                msg = f"unknown key '{head}'; valid keys: {', '.join(Study.model_fields)}"
            else:
                info = Study.model_fields.get(str(head))
                valid = f" Valid: {info.description}." if info and info.description else ""
                msg = f"{err['msg']}. Given: {err.get('input')!r}.{valid}"
            problems.append(Problem(file, msg, ".".join(str(p) for p in loc), line, col))
        raise InputError(problems) from None
    grid, disp, problems = {}, {}, []
    for section, parse in (("vary", parse_values), ("disperse", parse_dispersion)):
        for key, val in getattr(study, section).items():
            try:
                if section == "vary":
                    grid[key] = val if isinstance(val, list) else parse(key, str(val))
                    check_arm(key, grid[key])
                else:
                    disp[key] = parse(val)
            except InputError as exc:
                file, line, col = _mark_for(marks, (section, key), label)
                for p in exc.problems:
                    problems.append(Problem(file, p.message, f"{section}.{key}", line, col))
    if problems:
        raise InputError(problems)
    return study, grid, disp
