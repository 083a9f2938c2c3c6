"""The journal's records: a fixed-size header and payload, verified by a CRC-32.

A record is ``magic | cycle | crc32 | floats`` then the payload
``[row of the cycle | head | controller snapshot | bench snapshot]`` (float64). Its layout
(:class:`JournalLayout`) is sealed in the manifest and checked on every resume.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field

import numpy as np

from ..profile.errors import InputError
from ..spec.layout import Layout
from ..spec.statistics import STATISTICS

COLUMNS = list(STATISTICS)
_MAGIC = b"FBJ1"
_HEADER = struct.Struct("<4sIII")  # magic, cycle, crc32 of the payload, payload floats

PART_BYTES = 4 * 1024 * 1024  # the journal is compacted once about this much is written


class JournalDamaged(InputError):
    """The journal cannot be resumed from: the message says what is wrong."""


@dataclass(frozen=True)
class JournalLayout:
    """Sizes of a journal record; sealed in the manifest, checked on every resume."""

    controller_floats: int
    bench_floats: int
    #: what the campaign carries across cycles besides the controller and the bench
    head: Layout

    @property
    def floats(self) -> int:
        return len(COLUMNS) + self.head.size + self.controller_floats + self.bench_floats

    @property
    def record_bytes(self) -> int:
        return _HEADER.size + 8 * self.floats

    @property
    def part_rows(self) -> int:
        """Cycles per parquet part: 1000, fewer when records are large (learning)."""
        for rows in (1000, 500, 200, 100, 50, 20, 10):
            if rows * self.record_bytes <= PART_BYTES:
                return rows
        return 10

    @property
    def signature(self) -> str:
        cols = ",".join(COLUMNS)
        return (
            f"journal/v1/row:{len(COLUMNS)}:{zlib.crc32(cols.encode()):08x}/{self.head.signature}"
            f"/controller:{self.controller_floats}/bench:{self.bench_floats}"
        )


@dataclass
class Entry:
    """One verified record: the cycle it closes, its row, head and snapshots."""

    cycle: int
    row: np.ndarray
    head: np.ndarray
    controller: np.ndarray
    bench: np.ndarray


@dataclass
class Recovery:
    """What a resume starts from, and what verifying the journal repaired."""

    last: Entry
    notes: list[str] = field(default_factory=list)


def pack(layout: JournalLayout, cycle: int, row, head, controller, bench) -> bytes:
    payload = np.concatenate([np.asarray(row, float), head, controller, bench]).astype(
        "<f8", copy=False
    )
    if payload.size != layout.floats:
        raise ValueError(f"journal record of {payload.size} floats, layout says {layout.floats}")
    data = payload.tobytes()
    return _HEADER.pack(_MAGIC, cycle, zlib.crc32(data), payload.size) + data


def unpack(layout: JournalLayout, raw: bytes) -> Entry | None:
    """The entry of a record, or None when it does not verify."""
    if len(raw) != layout.record_bytes:
        return None
    magic, cycle, crc, n = _HEADER.unpack_from(raw)
    data = raw[_HEADER.size :]
    if magic != _MAGIC or n != layout.floats or zlib.crc32(data) != crc:
        return None
    v = np.frombuffer(data, dtype="<f8").astype(float)
    a = len(COLUMNS)
    b = a + layout.head.size
    c = b + layout.controller_floats
    return Entry(cycle, v[:a], v[a:b], v[b:c], v[c:])
