"""Load a profile: bundled names, ``extends`` chains, validation with positions."""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from ..spec.statistics import STATISTICS
from . import yaml_source
from .errors import InputError, Problem
from .fields import bounds_of, deep_merge, section_of
from .physics import Check, validated
from .schema import REQUIRED_ROOT_SECTIONS, Limit, Profile
from .yaml_source import Key, Marks

_PACKAGE = Path(__file__).resolve().parents[1]


def profiles_dir() -> Path:
    """Folder of the bundled profiles (inside the wheel, or the repository's ``profiles/``)."""
    inside = _PACKAGE / "_profiles"
    return inside if inside.is_dir() else _PACKAGE.parent / "profiles"


def bundled_profiles() -> dict[str, Path]:
    """Bundled profile name -> file."""
    return {p.stem: p for p in sorted(profiles_dir().glob("*.yaml"))}


def locate(spec: str, relative_to: Path | None = None) -> Path:
    """Resolve a profile argument: a bundled name (``brun2000``) or a path."""
    bundled = bundled_profiles()
    candidate = Path(spec)
    if relative_to is not None and not candidate.is_absolute():
        candidate = relative_to / candidate
    if candidate.exists() or "/" in spec or spec.endswith((".yaml", ".yml")):
        return candidate
    if spec in bundled:
        return bundled[spec]
    return candidate


def _suggest(word: str, options) -> str:
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f" Did you mean '{close[0]}'?" if close else ""


def _parent(spec, path: Path, label: str, chain: tuple[Path, ...], line: int, col: int) -> Path:
    """The file that ``extends: spec`` in ``path`` names (InputError when it cannot be)."""

    def refuse(message: str) -> InputError:
        return InputError.single(label, message, path="extends", line=line, column=col)

    bundled = ", ".join(bundled_profiles())
    if not isinstance(spec, str) or not spec:
        raise refuse(
            f"'extends' must name a bundled profile ({bundled}) or a path to a .yaml file; "
            f"given {spec!r}"
        )
    if spec not in bundled_profiles() and not spec.endswith((".yaml", ".yml")):
        raise refuse(
            f"'extends: {spec[:80]}' is neither a bundled profile ({bundled}) nor a path to a "
            ".yaml file." + _suggest(spec, bundled_profiles())
        )
    parent = locate(spec, path.parent)
    if parent.resolve() in chain or parent.resolve() == path.resolve():
        names = " -> ".join(str(p) for p in (*chain, path.resolve(), parent.resolve()))
        raise refuse(f"'extends' makes a loop: {names}")
    if not parent.is_file():
        why = "is a directory" if parent.is_dir() else "does not exist"
        raise refuse(
            f"'extends: {spec}' {why}; valid: a bundled profile ({bundled}) or a path to a "
            ".yaml file relative to this file"
        )
    return parent


def _read_chain(path: Path, label: str, chain: tuple[Path, ...]) -> tuple[dict, Marks]:
    """Read ``path`` and, recursively, what it extends; merge them, child over parent (a
    history file the profile names is read into it, relative to the profile)."""
    data, marks = yaml_source.load(path, label)
    if "history" in str(data.get("references", "")):  # numpy only for a history
        from .history_file import inline_history

        inline_history(data, marks, path, label)
    if "extends" not in data:
        missing = [s for s in REQUIRED_ROOT_SECTIONS if s not in data]
        if missing:
            raise InputError.single(
                label,
                f"missing section(s) {', '.join(missing)}: a profile without 'extends' must "
                f"state {', '.join(REQUIRED_ROOT_SECTIONS)} (an empty mapping {{}} takes every "
                "default), or start with 'extends: brun2000' to inherit them",
                line=1,
                column=1,
            )
        return data, marks
    parent_spec = data.pop("extends")
    if "name" not in data:  # its own name, not its parent's: the file's
        data["name"] = path.stem
    _, line, col = marks[("extends",)]
    parent = _parent(parent_spec, path, label, chain, line, col)
    try:
        parent_data, parent_marks = _read_chain(parent, str(parent), (*chain, path.resolve()))
    except InputError as exc:
        exc.problems.append(
            Problem(
                label,
                f"(the error above is in the profile it extends, '{parent_spec}')",
                "extends",
                line,
                col,
            )
        )
        raise
    merged_marks = dict(parent_marks)
    merged_marks.update(marks)
    merged = deep_merge(parent_data, data)
    _absolute_wins(merged, data.get("acceptance"))
    return merged, merged_marks


def _absolute_wins(merged: dict, stated) -> None:
    """A bound a profile states in absolute terms replaces a share of the plateau it
    inherits for that bound (``max`` over ``max_pct``; ``min`` or ``max`` over
    ``within_pct``)."""
    if not isinstance(stated, dict) or not isinstance(merged.get("acceptance"), dict):
        return
    for name, own in stated.items():
        lim = merged["acceptance"].get(name)
        if not isinstance(own, dict) or not isinstance(lim, dict):
            continue
        if "max" in own and "max_pct" not in own:
            lim.pop("max_pct", None)
        if ("min" in own or "max" in own) and "within_pct" not in own:
            lim.pop("within_pct", None)


def _mark_for(marks: Marks, loc: Key, default_file: str) -> tuple[str, int, int]:
    for n in range(len(loc), -1, -1):
        if loc[:n] in marks:
            return marks[loc[:n]]
    return (default_file, 0, 0)


def _model_at(loc: Key) -> type[BaseModel] | None:
    """The section model that holds the key at ``loc`` (for 'did you mean')."""
    model: Any = Profile
    for depth, part in enumerate(loc):
        if isinstance(part, int) or model is None:
            return None
        if part == "acceptance":  # statistic name -> a Limit
            return Limit if len(loc) > depth + 1 else None
        if depth == 0 and part == "plant":  # the keys of bench:, described as there
            part = "bench"
        info = model.model_fields.get(part)
        if info is None:
            return None
        model = section_of(info.annotation)
    return model


#: the unit a key's name ends in (docs/profile-reference.md: every key is SI)
UNITS = {"_m": "metres", "_s": "seconds", "_n": "newtons", "_pa": "pascals", "_kg": "kilograms",
         "_v": "volts", "_hz": "hertz", "_m2": "square metres", "_m3": "cubic metres",
         "_n_m": "N/m", "_n_s_m": "N s/m", "_m_s": "m/s", "_m_s2": "m/s^2", "_k": "kelvin",
         "_mm": "millimetres", "_m3_s_pa": "m3/(s Pa)"}  # fmt: skip


def unit_of(key: str) -> str:
    """The unit a key's name says (its longest matching suffix), or ''."""
    ends = [suffix for suffix in UNITS if key.endswith(suffix)]
    return UNITS[max(ends, key=len)] if ends else ""


def _describe_valid(loc: Key) -> str:
    """What a leaf key takes, in a few words; '' for a section (its keys say it)."""
    parent = _model_at(loc[:-1]) if loc else None
    if parent is None or not isinstance(loc[-1], str):
        return ""
    info = parent.model_fields.get(loc[-1])
    if info is None or section_of(info.annotation) is not None:
        return ""
    bounds = bounds_of(info)
    ann = getattr(info.annotation, "__name__", str(info.annotation))
    unit = unit_of(loc[-1])
    what = f"{ann} in {unit}" if unit else ann
    rng = f" {' and '.join(bounds)}" if bounds else ""
    if info.is_required():  # no default to name: the field must be given
        return f" Valid: {what}{rng} ({info.description}; required)."
    default = info.default
    shown = f"{default:g}" if isinstance(default, float) else repr(default)
    return f" Valid: {what}{rng} (default {shown}: {info.description})."


def _misplaced(key: str, loc: Key) -> str:
    """Where ``key`` would be a key, when it is one of a section beside ``loc`` (an
    indentation slip, say)."""
    parent = _model_at(loc)
    if parent is None:
        return ""
    for name, info in parent.model_fields.items():
        sub = section_of(info.annotation)
        if sub is not None and key in sub.model_fields:
            where = ".".join([*map(str, loc), name])
            return f" '{key}' is a key of {where}: is it indented under '{name}:'?"
    return ""


def _pydantic_problems(exc: ValidationError, marks: Marks, label: str) -> list[Problem]:
    problems = []
    for err in exc.errors():
        loc: Key = tuple(err["loc"])
        file, line, col = _mark_for(marks, loc, label)
        dotted = ".".join(str(p) for p in loc)
        kind = err["type"]
        if kind == "extra_forbidden":
            parent = _model_at(loc[:-1])
            options = list(parent.model_fields) if parent else []
            hint = _misplaced(str(loc[-1]), loc[:-1]) or _suggest(str(loc[-1]), options)
            valid = f" Valid keys here: {', '.join(options)}." if options else ""
            msg = f"unknown key '{loc[-1]}'.{hint}{valid}"
        elif kind == "missing":
            msg = f"required key '{loc[-1]}' is missing.{_describe_valid(loc)}"
        else:
            given = err.get("input")
            text = err["msg"].removeprefix("Value error, ")
            given_s = "" if isinstance(given, dict) else f" Given: {_short(repr(given))}."
            msg = f"{text}.{given_s}{_describe_valid(loc)}"
        problems.append(Problem(file, msg, dotted, line, col))
    return problems


def _acceptance_problems(data: dict, marks: Marks, label: str) -> list[Problem]:
    acc = data.get("acceptance")
    if not isinstance(acc, dict):
        return []
    problems = []
    for name in acc:
        if name not in STATISTICS or name == "cycle":
            file, line, col = _mark_for(marks, ("acceptance", name), label)
            stats = [s for s in STATISTICS if s != "cycle"]
            problems.append(
                Problem(
                    file,
                    f"'{name}' is not a per-cycle statistic.{_suggest(name, stats)} "
                    f"Valid: {', '.join(stats)}.",
                    f"acceptance.{name}",
                    line,
                    col,
                )
            )
    return problems


def load_profile(spec: str | Path, checks: Sequence[Check] = ()) -> Profile:
    """Read, merge and validate a profile, then run ``checks`` on it (the plant's, the
    references', the controller's: the layers above pass theirs); raise :class:`InputError`
    with every problem, each at its file position."""
    path = locate(str(spec))
    label = str(spec)
    if not path.exists() and "/" not in str(spec) and not str(spec).endswith((".yaml", ".yml")):
        raise InputError.single(
            label,
            f"no such file, and not a bundled profile (bundled: "
            f"{', '.join(bundled_profiles())}).{_suggest(str(spec), bundled_profiles())}",
        )
    data, marks = _read_chain(path, label, ())
    problems = _acceptance_problems(data, marks, label)
    profile, refused, physics = validated(data, checks)
    if refused is not None:
        problems += _pydantic_problems(refused, marks, label)
    for dotted, msg in physics:
        loc = tuple(int(k) if k.isdigit() else k for k in dotted.split("."))
        file, line, col = _mark_for(marks, loc, label)
        problems.append(Problem(file, msg, dotted, line, col))
    if problems:
        raise InputError(_sorted(problems, label))
    return profile


def _sorted(problems: list[Problem], label: str) -> list[Problem]:
    """Order by position; say so when the offending line is in a profile that is extended."""
    out = [
        p
        if p.file == label
        else Problem(
            p.file,
            f"{p.message} (inherited by {label} through 'extends': the profile it "
            "extends sets this)",
            p.path,
            p.line,
            p.column,
        )
        for p in problems
    ]
    return sorted(out, key=lambda p: (p.file != label, p.file, p.line, p.column))


def plain(profile: Profile) -> dict:
    """The profile as plain data that validates back to it: ``plant:`` as stated, or
    left out."""
    data = profile.model_dump(mode="json", exclude={"plant"})
    if profile.plant is None:
        return data
    stated = profile.plant.model_dump(mode="json", exclude_none=True)
    keys = list(data)
    at = keys.index("bench") + 1
    return {k: data[k] for k in keys[:at]} | {"plant": stated} | {k: data[k] for k in keys[at:]}


def apply_overrides(
    profile: Profile, overrides: dict, label: str = "--vary", checks: Sequence[Check] = ()
) -> Profile:
    """``profile`` with dotted keys set to new values, validated like a file (the schema
    and ``checks``).

    Raises :class:`InputError` naming the key, with "did you mean" for a key that
    does not exist.
    """
    data = plain(profile)
    bench = {"plant": data["bench"]}  # what a plant.* key may name: a key of bench:
    problems = []
    for key, value in overrides.items():
        parts = key.split(".")
        problem = _missing_key(bench if parts[0] == "plant" else data, parts, key, label)
        if problem is not None:
            problems.append(problem)
            continue
        node = data
        for part in parts[:-1]:
            if node.get(part) is None:  # plant: or a section of it, not stated so far
                node[part] = {}
            node = node[part]
        node[parts[-1]] = value
        if parts[0] == "acceptance" and len(parts) == 3:  # an absolute bound set: it wins
            _absolute_wins(data, {parts[1]: {parts[2]: value}})
        if key.endswith("waveform.history.file"):  # a new history: read it (from here)
            from .history_file import inline_history

            node.pop("points_n", None)
            inline_history(data, {}, Path.cwd() / "--set", label)
    if problems:
        raise InputError(problems)
    result, refused, physics = validated(data, checks)
    schema = _pydantic_problems(refused, {}, label) if refused is not None else []
    if schema or physics:
        raise InputError(schema + [Problem(label, msg, path) for path, msg in physics])
    return result


def _missing_key(data: dict, parts: list[str], key: str, label: str) -> Problem | None:
    """The problem of a dotted key that ``data`` does not have, with "did you mean"."""
    node = data
    for depth, part in enumerate(parts):
        if not isinstance(node, dict) or part not in node:
            options = list(node) if isinstance(node, dict) else []
            where = ".".join(parts[:depth]) or "the top level"
            return Problem(
                label,
                f"'{part}' is not a key of {where}.{_suggest(part, options)} Valid keys there: "
                f"{', '.join(options)}.",
                key,
            )
        node = node[part]
    return None


def _short(text: str, most: int = 120) -> str:
    """A value as the error shows it: its start, and how long it is when that is all."""
    return text if len(text) <= most else f"{text[:most]}... ({len(text)} characters)"
