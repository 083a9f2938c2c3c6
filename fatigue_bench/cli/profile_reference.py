"""Generate the profile reference from the schema (a test keeps them in step).

``python -m fatigue_bench.cli.profile_reference docs/profile-reference.md``
rewrites the part of that page between the two markers.
"""

from __future__ import annotations

import sys
import typing
from pathlib import Path

from pydantic import BaseModel

from ..control.strategy_table import STRATEGIES
from ..profile.fields import bounds_of, section_of
from ..profile.relative_limits import PLATEAU_RELATIVE
from ..profile.schema import Profile
from ..spec.statistics import STATISTICS

#: keys whose valid values a table of the code gives (the schema takes text)
CHOICES = {"references.switch.strategy": " \\| ".join(f"`{k}`" for k in STRATEGIES)}

START = "<!-- profile-reference:start (generated from the schema; do not edit) -->"
END = "<!-- profile-reference:end -->"


def _type_name(ann) -> str:
    origin = typing.get_origin(ann)
    if origin is typing.Literal:
        return " \\| ".join(f"`{a}`" for a in typing.get_args(ann))
    if origin is list:
        if _list_section(ann) is not None:
            return "list of sections"
        (item,) = typing.get_args(ann)
        if typing.get_origin(item) is typing.Annotated:
            item = typing.get_args(item)[0]
        return f"list of {getattr(item, '__name__', item)}"
    args = [a for a in typing.get_args(ann) if a is not type(None)]
    if origin is not None and len(args) < len(typing.get_args(ann)):  # X | None
        return " or ".join(_type_name(a) for a in args) + ", optional"
    return getattr(ann, "__name__", str(ann))


def _list_section(ann) -> type[BaseModel] | None:
    """The section a list (optional or not) holds, or None."""
    for a in (ann, *typing.get_args(ann)):
        if typing.get_origin(a) is list:
            (item,) = typing.get_args(a)
            if isinstance(item, type) and issubclass(item, BaseModel):
                return item
    return None


def _range(info) -> str:
    return ", ".join(bounds_of(info))


def _rows(model: type[BaseModel], prefix: str):
    for name, info in model.model_fields.items():
        ann = info.annotation
        key = f"{prefix}{name}"
        if key == "plant":  # bench:'s keys again, any subset of them
            yield (
                f"| **`{key}`** | section, optional | not stated | the keys of `bench` | "
                f"{info.description} |"
            )
            continue
        section = section_of(ann)
        if section is not None:
            optional = "" if section is ann else ", optional"
            default = "" if section is ann else "not stated"
            doc = " ".join((section.__doc__ or "").strip().split("\n\n")[0].split())
            yield f"| **`{key}`** | section{optional} | {default} | | {doc} |"
            yield from _rows(section, key + ".")
            continue
        default = "required" if info.is_required() else f"`{info.default!r}`"
        kind = CHOICES[key] if key in CHOICES else _type_name(ann)
        if isinstance(info.default, float):
            default = f"`{info.default:.6g}`"
        yield f"| `{key}` | {kind} | {default} | {_range(info)} | {info.description} |"
        item = _list_section(ann)
        if item is not None:  # each item's keys
            yield from _rows(item, key + "[].")


def profile_reference_markdown() -> str:
    lines = [START, "", "| key | type | default | valid | meaning |", "|---|---|---|---|---|"]
    lines += list(_rows(Profile, ""))
    lines += [
        "",
        "Every key ending in `_m`, `_s`, `_n`, `_pa`, ... is in that SI unit. `acceptance` maps a "
        "per-cycle statistic to `{min: ..., max: ...}` (either or both), with `action: stop` "
        "to end the test at the first breach; for the load's statistics "
        f"({', '.join(f'`{n}`' for n in PLATEAU_RELATIVE)}) a limit may be said in % of the "
        "profile's plateau instead, `{within_pct: 2}` or `{max_pct: 1}`, which follows the "
        "plateau of the profile at hand (a profile that extends it, a `--set`); an absolute "
        "bound stated over an inherited share wins. The statistics are:",
        "",
        "| statistic | unit | definition |",
        "|---|---|---|",
    ]
    lines += [
        f"| `{k}` | {s.unit} | {s.definition} |" for k, s in STATISTICS.items() if k != "cycle"
    ]
    lines += ["", END]
    return "\n".join(lines)


def update_page(path: Path) -> bool:
    """Rewrite the generated part of ``path``; return True if it changed."""
    text = path.read_text()
    head, _, rest = text.partition(START)
    _, _, tail = rest.partition(END)
    new = head + profile_reference_markdown() + tail
    if new != text:
        path.write_text(new)
    return new != text


if __name__ == "__main__":
    print("updated" if update_page(Path(sys.argv[1])) else "up to date")
