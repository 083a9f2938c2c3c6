"""Flat float layouts declared once: names, sizes and a version.

The compiled code works on flat ``float64`` arrays (numba sees nothing else), and a
run folder stores those arrays to resume bit for bit. A :class:`Layout` declares
such an array once, field by field; everything else is generated from it:

* ``layout.index``: a named tuple of offsets (``st[S.mode]`` in compiled code; numba
  freezes a global named tuple of ints into constants),
* ``layout.size``, ``layout.names()`` (one name per float, ``obs_a[5]`` for arrays),
* ``layout.signature``: the version, size and field names, so that a stored array
  is only ever read back with the layout that wrote it.
"""

from __future__ import annotations

import collections
import hashlib
from dataclasses import dataclass


@dataclass(frozen=True)
class Field:
    """One named entry of a layout: ``size`` floats (a matrix is stored row-major)."""

    name: str
    doc: str
    size: int = 1
    #: what the field is, where a layout groups its fields (the record: truth, sensed,
    #: controller)
    kind: str = ""


class Layout:
    """A flat float array of named fields, in order."""

    def __init__(self, name: str, version: int, fields: list[Field]):
        self.name = name
        self.version = version
        self.fields = tuple(fields)
        offsets, at = [], 0
        for f in self.fields:
            if f.size < 1:
                raise ValueError(f"{name}.{f.name}: size must be at least 1")
            offsets.append(at)
            at += f.size
        self.size = at
        names = [f.name for f in self.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"{name}: duplicate field names")
        cls = collections.namedtuple(f"{name.title().replace('_', '')}Index", names)
        self.index = cls(*offsets)
        self._offsets = dict(zip(names, offsets, strict=True))

    def offset(self, field: str) -> int:
        return self._offsets[field]

    def slice(self, field: str) -> slice:
        f = next(f for f in self.fields if f.name == field)
        at = self._offsets[field]
        return slice(at, at + f.size)

    def names(self) -> list[str]:
        """One name per float: the field's, or ``field[i]`` inside an array field."""
        out = []
        for f in self.fields:
            out += [f.name] if f.size == 1 else [f"{f.name}[{i}]" for i in range(f.size)]
        return out

    @property
    def signature(self) -> str:
        digest = hashlib.sha256(",".join(self.names()).encode()).hexdigest()[:12]
        return f"{self.name}/v{self.version}/{self.size}/{digest}"

    def __repr__(self) -> str:
        return f"Layout({self.signature})"
