"""What every profile section is made of: a strict frozen model and documented fields."""

from __future__ import annotations

import copy
import re
import typing
from typing import Optional

from pydantic import BaseModel, ConfigDict, Field, create_model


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


def section_of(annotation) -> type[BaseModel] | None:
    """The section an annotation is, or is optionally (``Section | None``); else None."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    if len(args) == 1 and isinstance(args[0], type) and issubclass(args[0], BaseModel):
        return args[0]
    return None


def _f(default, description: str, **limits):
    return Field(default, description=description, **limits)


def bounds_of(info) -> list[str]:
    """A field's bounds as text (``["> 0", "<= 3600"]``), from its pydantic metadata."""
    out = []
    for meta in info.metadata:
        for attr, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            val = getattr(meta, attr, None)
            if val is not None:
                out.append(f"{sym} {val:g}" if isinstance(val, float) else f"{sym} {val}")
    return out


def deep_merge(base: dict, over: dict) -> dict:
    """``over`` on top of ``base``, mapping by mapping; a key set to ``null`` in ``over`` is
    taken out (a setting goes back to its default; an inherited acceptance limit is gone)."""
    out = dict(base)
    for k, v in over.items():
        if v is None:
            out.pop(k, None)
        elif isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def partial(model: type[Section], name: str) -> type[Section]:
    """``model`` with every key optional (``None``: not stated), sections included, each
    key keeping its type, bounds and description: a subset of ``model``'s keys to lay
    over a full one. Checks across keys are the full model's, on the result."""
    fields = {}
    for key, info in model.model_fields.items():
        ann = info.annotation
        if isinstance(ann, type) and issubclass(ann, Section):
            ann = partial(ann, f"{name}{ann.__name__}")
        field = copy.copy(info)
        field.default, field.annotation = None, Optional[ann]  # noqa: UP045
        fields[key] = (Optional[ann], field)  # noqa: UP045
    return create_model(name, __base__=Section, __doc__=model.__doc__, **fields)


def flatten(data: dict, prefix: str = "") -> dict:
    """Nested mappings as one, keyed by dotted paths (an empty mapping stays a value)."""
    out = {}
    for k, v in data.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out
