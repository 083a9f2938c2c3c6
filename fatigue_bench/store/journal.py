"""The run's journal: every completed cycle's row and the state after it, self-verifying.

Files of a run folder written here::

    journal.bin       fixed-size records, one per completed cycle (and one for the start):
                      a header (magic, cycle, CRC-32 of the payload) and the payload
                      [row of the cycle | head | controller snapshot | bench snapshot]
    cycles.parts/     the rows in parquet parts of ``part_rows`` cycles each, written once
                      when a part is complete: part-00000001-00001000.parquet, ...
    cycles.csv        the same rows as text, appended and flushed cycle by cycle (a mirror
                      for people and scripts; ``outputs.csv: false`` leaves it out)

Per cycle the record is appended (and handed to the OS) first, then the CSV line; every
``part_rows`` cycles the part is written and the journal is compacted to its last record,
so appending and resuming cost the same after ten cycles or ten million. A crash (even
``kill -9``) loses at most the cycle in progress. On a real bench (``durable``) parts and
compactions are synced to the disk, so a power cut loses at most the cycles since the last
part; a simulation, which can always run its cycles again, leaves that to the OS.

:meth:`Journal.recover` verifies all of it before a resume: parts consecutive from cycle
1, records whose checksums hold and whose cycles follow one another, a finite state; a
damaged tail goes back to the last record that verifies (those cycles run again, and it
says so); the CSV mirror is repaired from the journal. What cannot be repaired is refused
with the reason, never resumed into a different table.
"""

from __future__ import annotations

import os
import re
from functools import cache
from pathlib import Path

import numpy as np

from . import csv_mirror
from .arrow import arrow, table_of
from .files import atomic_writer, fsync_dir, not_a_link, open_append, truncate
from .journal_records import (
    COLUMNS,
    PART_BYTES,
    Entry,
    JournalDamaged,
    JournalLayout,
    Recovery,
    pack,
    unpack,
)
from .record import JOURNAL, MIRROR, PARTS

__all__ = [
    "COLUMNS",
    "PART_BYTES",
    "Journal",
    "JournalDamaged",
    "JournalLayout",
]

_PART = re.compile(r"^part-(\d{8})-(\d{8})\.parquet$")


@cache
def _schema():
    pa, _ = arrow()
    return pa.schema([(c, pa.int64() if c == "cycle" else pa.float64()) for c in COLUMNS])


class Journal:
    def __init__(self, folder: Path, layout: JournalLayout, csv: bool = True, durable: bool = True):
        self.folder = folder
        self.layout = layout
        self.csv = csv
        #: sync parts and compactions to the disk (a real bench: its cycles cannot be rerun)
        self.durable = durable
        self.path = folder / JOURNAL
        self.parts = folder / PARTS
        self.csv_path = folder / MIRROR
        self._file = None
        self._csv = None
        self._tail: list[np.ndarray] = []  # rows since the last part
        self._last_record: bytes | None = None
        #: the head of the last record (what the runner carries across cycles)
        self.head = np.zeros(layout.head.size)

    # --- records -------------------------------------------------------------------
    def _read_records(self) -> tuple[list[Entry], int, int]:
        """Verified consecutive entries from the start of journal.bin; the bytes they span
        and the file's size."""
        size = self.path.stat().st_size if self.path.exists() else 0
        rb = self.layout.record_bytes
        out: list[Entry] = []
        with open(self.path, "rb") if size else open(os.devnull, "rb") as f:
            while True:
                raw = f.read(rb)
                if len(raw) < rb:
                    break
                e = unpack(self.layout, raw)
                if e is None or (out and e.cycle != out[-1].cycle + 1):
                    break
                out.append(e)
        return out, len(out) * rb, size

    # --- a new run ---------------------------------------------------------------------
    def start(self, head: np.ndarray, controller: np.ndarray, bench: np.ndarray) -> None:
        """A new journal: the record of the state before cycle 1."""
        self.parts.mkdir(exist_ok=True)
        row = np.full(len(COLUMNS), np.nan)
        row[0] = 0
        rec = pack(self.layout, 0, row, head, controller, bench)
        self.head = np.asarray(head, float).copy()
        with atomic_writer(self.path) as f:
            f.write(rec)
        self._last_record = rec
        if self.csv:
            with atomic_writer(self.csv_path) as f:
                f.write((",".join(COLUMNS) + "\n").encode())
        self._open()

    def _open(self) -> None:
        not_a_link(self.parts)
        self._file = open_append(self.path)
        if self.csv:
            self._csv = open_append(self.csv_path, binary=False)

    # --- resume ----------------------------------------------------------------------
    def recover(self) -> Recovery:
        """Verify the journal and the parts, repair a damaged tail, return the last state."""
        not_a_link(self.parts)
        entries, good_bytes, size = self._read_records()
        last_part = self._last_part(entries[0].cycle if entries else 0)
        last = self._check(entries, last_part)
        notes = []
        if size > good_bytes:
            kind = (
                "was cut short (a crash while writing it)"
                if size - good_bytes < self.layout.record_bytes
                else "does not verify (damaged)"
            )
            notes.append(
                f"journal.bin: the record after cycle {last.cycle} {kind}; going back to "
                f"cycle {last.cycle}: cycles from {last.cycle + 1} on run again"
            )
            truncate(self.path, good_bytes)
        self._tail = [e.row for e in entries if e.cycle > last_part]
        self._last_record = None
        if self.csv:
            notes += csv_mirror.repair(self.csv_path, last.cycle, self._tail, self.all_rows())
        self._open()
        self.head = last.head.copy()
        return Recovery(last, notes)

    def _check(self, entries: list[Entry], last_part: int) -> Entry:
        """The last entry, once the verified entries and the parts make one table and a
        finite state (JournalDamaged otherwise)."""
        if not entries:
            raise JournalDamaged.single(
                str(self.path),
                "holds no record that verifies (missing, emptied or overwritten): the "
                "state the run stopped in is lost and the run cannot be resumed; its "
                f"completed cycles stay in {self.parts.name}/ and {self.csv_path.name}; "
                "start a new run",
            )
        first, last = entries[0], entries[-1]
        if first.cycle > last_part:
            raise JournalDamaged.single(
                str(self.parts),
                f"ends at cycle {last_part}, but the journal goes on from cycle {first.cycle}: "
                f"the rows of cycles {last_part + 1}-{first.cycle} are missing (a part was "
                "deleted); the run cannot be resumed into a complete table",
            )
        if last.cycle < last_part:
            raise JournalDamaged.single(
                str(self.path),
                f"ends at cycle {last.cycle}, before the last part of the table (cycle "
                f"{last_part}): the state after cycle {last_part} is lost",
            )
        for e in entries:
            if e.cycle and int(e.row[0]) != e.cycle:
                raise JournalDamaged.single(
                    str(self.path), f"record {e.cycle} holds row {e.row[0]}"
                )
        if not np.all(np.isfinite(np.concatenate([last.controller, last.bench]))):
            raise JournalDamaged.single(
                str(self.path),
                f"the state after cycle {last.cycle} is not finite (NaN or infinity): it cannot "
                "be resumed from; start a new run",
            )
        return last

    def _part_name(self, last: int) -> Path:
        return self.parts / f"part-{last - self.layout.part_rows + 1:08d}-{last:08d}.parquet"

    def _last_part(self, boundary: int) -> int:
        """The last cycle in the parts, checked without listing them all (a resume costs the
        same whatever the campaign's length): the journal starts at the last part's end, or
        one part earlier when a crash came between writing a part and compacting."""
        rows = self.layout.part_rows
        if boundary % rows:
            raise JournalDamaged.single(
                str(self.path), f"starts at cycle {boundary}, not at the end of a part"
            )
        if boundary and not self._part_name(boundary).is_file():
            raise JournalDamaged.single(
                str(self.parts),
                f"lacks {self._part_name(boundary).name}: the rows of cycles "
                f"{boundary - rows + 1}-{boundary} are missing (a part was deleted); the run "
                "cannot be resumed into a complete table",
            )
        return boundary + rows if self._part_name(boundary + rows).is_file() else boundary

    def _part_ranges(self) -> list[tuple[int, int]]:
        if not self.parts.is_dir():
            return []
        ranges = []
        for p in self.parts.iterdir():
            m = _PART.match(p.name)
            if m:
                ranges.append((int(m[1]), int(m[2])))
            elif not p.name.startswith("."):
                raise JournalDamaged.single(str(p), "is not a part of the cycle table")
        ranges.sort()
        expect = 1
        for a, b in ranges:
            if a != expect or b < a:
                raise JournalDamaged.single(
                    str(self.parts),
                    f"has a gap: the part of cycles {expect}- is missing (found {a}-{b}); "
                    "the run cannot be resumed into a complete table",
                )
            expect = b + 1
        return ranges

    # --- the loop --------------------------------------------------------------------
    def append(self, cycle: int, row: np.ndarray, head, controller, bench) -> None:
        """Journal one completed cycle: the record first, then the CSV line, then (every
        ``part_rows`` cycles) the part and the compaction."""
        rec = pack(self.layout, cycle, row, head, controller, bench)
        self._file.write(rec)
        self._file.flush()
        self._last_record = rec
        self.head = np.asarray(head, float).copy()
        if self._csv is not None:
            self._csv.write(csv_mirror.row_text(row) + "\n")
            self._csv.flush()
        self._tail.append(np.asarray(row, float).copy())
        if cycle % self.layout.part_rows == 0:
            self._write_part(cycle)

    def _write_part(self, cycle: int) -> None:
        rows = np.vstack(self._tail)
        first = int(rows[0, 0])
        table = _table(rows)
        _, pq = arrow()
        durable = self.durable
        with atomic_writer(self.parts / f"part-{first:08d}-{cycle:08d}.parquet", durable) as f:
            pq.write_table(table, f, compression="zstd")
        if durable:
            fsync_dir(self.parts)
            if self._csv is not None:
                os.fsync(self._csv.fileno())
        # compact: the journal keeps the record of this cycle only
        self._file.close()
        with atomic_writer(self.path, durable) as f:
            f.write(self._last_record)
        if durable:
            fsync_dir(self.folder)
        self._file = open_append(self.path)
        self._tail = []

    def close(self) -> None:
        for f in (self._file, self._csv):
            if f is not None:
                f.close()
        self._file = self._csv = None

    # --- the table -------------------------------------------------------------------
    def _part_batches(self):
        pa, pq = arrow()
        for a, b in self._part_ranges():
            path = self.parts / f"part-{a:08d}-{b:08d}.parquet"
            try:
                t = pq.read_table(path)
            except (OSError, pa.ArrowException) as exc:
                raise JournalDamaged.single(str(path), f"cannot be read ({exc})") from None
            cyc = t.column("cycle").to_numpy()
            if t.num_rows != b - a + 1 or cyc[0] != a or cyc[-1] != b:
                raise JournalDamaged.single(str(path), f"does not hold cycles {a}-{b}")
            yield t.select(COLUMNS).cast(_schema())

    def all_rows(self):
        """Every completed row, in order, part by part (memory: one part)."""
        for batch in self._part_batches():
            yield from np.column_stack([batch[c].to_numpy() for c in COLUMNS])
        yield from self._tail

    def write_table(self, path: Path) -> int:
        """Every completed row into one parquet file (streamed part by part: memory stays
        that of a part); returns the number of rows."""
        n, (_, pq) = 0, arrow()
        with atomic_writer(path) as f:
            with pq.ParquetWriter(f, _schema(), compression="zstd") as w:
                for t in self._part_batches():
                    w.write_table(t)
                    n += t.num_rows
                if self._tail:
                    w.write_table(_table(np.vstack(self._tail)))
                    n += len(self._tail)
        return n

    def last_row(self) -> dict | None:
        """The row of the last completed cycle, or None before the first."""
        if self._tail:
            row = self._tail[-1]
        else:
            ranges = self._part_ranges()
            if not ranges:
                return None
            a, b = ranges[-1]
            t = arrow()[1].read_table(self.parts / f"part-{a:08d}-{b:08d}.parquet")
            row = np.array([t.column(c)[-1].as_py() for c in COLUMNS], dtype=float)
        return dict(zip(COLUMNS, row.tolist(), strict=True))


def _table(rows: np.ndarray):
    return table_of({c: rows[:, i].astype(np.int64) if c == "cycle" else rows[:, i]
                     for i, c in enumerate(COLUMNS)})  # fmt: skip
