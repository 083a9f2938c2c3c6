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

from ..fatigue.counting import RESIDUE_MAX
from ..profile.errors import InputError
from ..spec.layout import Field, Layout
from ..spec.statistics import STATISTICS

COLUMNS = list(STATISTICS)
_MAGIC = b"FBJ1"
_HEADER = struct.Struct("<4sIII")  # magic, cycle, crc32 of the payload, payload floats

#: what the runner carries across cycles besides the controller and the bench
HEAD = Layout(
    "journal_head",
    2,
    [
        Field(
            "worst_cycle", "the cycle with the worst value of campaign.worst_statistic (0: none)"
        ),
        Field("worst_value", "that value (NaN: none yet)"),
        Field("reference_stiffness", "stiffness measured in the reference cycle (N/mm)"),
        Field("failing_cycles", "cycles so far that break an acceptance limit"),
        Field(
            "end_code",
            "0 running on; 1 the specimen failed; 2 a limit with action stop; 3 a run-out",
        ),
        Field("miner_closed", "Miner's damage of the rainflow cycles closed so far"),
        Field("residue_count", "turning points in the rainflow residue"),
        Field("residue", "the rainflow residue's turning points (N), open cycles", RESIDUE_MAX),
    ],
)
H = HEAD.index
END_RUNNING, END_SPECIMEN_FAILURE, END_LIMIT_STOP, END_RUNOUT = 0.0, 1.0, 2.0, 3.0

PART_BYTES = 4 * 1024 * 1024  # the journal is compacted once about this much is written


class JournalDamaged(InputError):
    """The journal cannot be resumed from: the message says what is wrong."""


@dataclass(frozen=True)
class JournalLayout:
    """Sizes of a journal record; sealed in the manifest, checked on every resume."""

    controller_floats: int
    bench_floats: int

    @property
    def floats(self) -> int:
        return len(COLUMNS) + HEAD.size + self.controller_floats + self.bench_floats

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
            f"journal/v1/row:{len(COLUMNS)}:{zlib.crc32(cols.encode()):08x}/{HEAD.signature}"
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
    b = a + HEAD.size
    c = b + layout.controller_floats
    return Entry(cycle, v[:a], v[a:b], v[b:c], v[c:])
