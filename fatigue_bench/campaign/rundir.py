"""The run folder on disk: never overwritten, every completed cycle kept, resumable.

Layout::

    profile.yaml      the fully resolved profile
    manifest.json     versions, seed, start/end, status and why
    cycles.csv        one row per completed cycle, appended and flushed as each finishes
    cycles.parquet    the same table, rewritten atomically every so often and at the end
    state.bin         after each completed cycle, the plant and controller state (float64
                      records: worst cycle, worst value, then the bench snapshot)
    summary.json      campaign aggregates and the acceptance verdict
    traces/           full time series of scheduled cycles (cycle-000001.parquet, ...)

Crash safety: a cycle's row is flushed to ``cycles.csv`` before its state record
is appended to ``state.bin``; on resume, the last complete state record wins,
rows beyond it are dropped and those cycles re-run, bit for bit.
"""

from __future__ import annotations

import csv
import json
import os
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from ..profile.errors import InputError
from .columns import STATISTICS

COLUMNS = list(STATISTICS)

# pyarrow's long operations (read_csv among them) install a SIGINT/SIGTERM handler of
# their own and raise ArrowCancelled when a signal arrives: a Ctrl-C during the final
# write would then lose the run's summary. Stop signals belong to the runner, which
# finishes the cycle in progress and writes everything before it stops.
pa.enable_signal_handlers(False)


def utc_now() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def write_json_atomic(path: Path, data: dict) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, allow_nan=True) + "\n")
    os.replace(tmp, path)


def new_run_dir(parent: Path, name: str) -> Path:
    """``parent/<name>-<UTC timestamp>``, with a suffix if that already exists."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    base = parent / f"{name}-{stamp}"
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f"{base.name}-{n}")
    return path


class RunFolder:
    """One run's folder; create it new, or open it to resume."""

    def __init__(self, path: Path):
        self.path = path
        self.csv_path = path / "cycles.csv"
        self.parquet_path = path / "cycles.parquet"
        self.manifest_path = path / "manifest.json"
        self.state_path = path / "state.bin"
        self.summary_path = path / "summary.json"
        self.traces = path / "traces"
        self._csv = None
        self._writer = None

    @classmethod
    def create(cls, path: Path) -> RunFolder:
        if path.exists() and (not path.is_dir() or any(path.iterdir())):
            hint = (
                f", or continue that run with --resume {path}"
                if (path / "manifest.json").is_file()
                else ""
            )
            raise InputError.single(
                str(path),
                "already exists and is not empty: a run folder is never overwritten; "
                f"choose another --out{hint}",
            )
        try:
            path.mkdir(parents=True, exist_ok=True)
            (path / "traces").mkdir(exist_ok=True)
        except OSError as exc:
            raise InputError.single(str(path), f"cannot be created: {exc.strerror}") from None
        return cls(path)

    @classmethod
    def open(cls, path: Path) -> RunFolder:
        folder = cls(path)
        for need in (folder.manifest_path, path / "profile.yaml", folder.state_path):
            if not need.is_file():
                raise InputError.single(
                    str(path),
                    f"is not a resumable run folder: {need.name} is missing "
                    "(give a folder written by 'fatigue-bench run')",
                )
        manifest = folder.read_manifest()  # refuses a damaged one
        rows = folder.journal_rows()
        if rows and folder.last_state(int(manifest["state_record_size"])) is None:
            raise InputError.single(
                str(folder.state_path),
                f"holds no complete state record, yet cycles.csv has {rows} completed "
                "cycles: the run folder is damaged and resuming would run them again from "
                "the start; start a new run",
            )
        return folder

    # --- journal ---------------------------------------------------------------
    def open_journal(self, keep_cycles: int) -> None:
        """Open ``cycles.csv`` for appending, keeping only its first ``keep_cycles`` rows."""
        rows: list[list[str]] = []
        if self.csv_path.exists():
            with self.csv_path.open(newline="") as f:
                reader = csv.reader(f)
                header = next(reader, None)
                for row in reader:
                    if len(row) != len(COLUMNS):  # a line cut by a crash
                        break
                    rows.append(row)
            if header != COLUMNS:
                rows = []
        rows = rows[:keep_cycles]
        with self.csv_path.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(COLUMNS)
            w.writerows(rows)
        self._csv = self.csv_path.open("a", newline="")
        self._writer = csv.writer(self._csv)

    def append(self, stats: dict) -> None:
        """Append one cycle's row and hand it to the OS (survives a kill of this process)."""
        self._writer.writerow(
            [repr(int(stats[c])) if c == "cycle" else repr(float(stats[c])) for c in COLUMNS]
        )
        self._csv.flush()

    def close_journal(self) -> None:
        if self._csv is not None:
            self._csv.close()
            self._csv = None

    def table(self):
        """The completed cycles as a pandas DataFrame read back from the journal (exact floats)."""
        types = {c: pa.int64() if c == "cycle" else pa.float64() for c in COLUMNS}
        table = pacsv.read_csv(
            self.csv_path, convert_options=pacsv.ConvertOptions(column_types=types)
        )
        df = table.to_pandas()
        return df.astype({c: "float64" for c in COLUMNS if c != "cycle"})

    def write_parquet(self):
        df = self.table()
        tmp = self.parquet_path.with_suffix(".parquet.tmp")
        pq.write_table(pa.Table.from_pandas(df, preserve_index=False), tmp)
        os.replace(tmp, self.parquet_path)
        return df

    # --- state -----------------------------------------------------------------
    def open_state(self, record_size: int) -> None:
        """Open ``state.bin`` for appending, cutting a record left incomplete by a crash."""
        self._record = record_size
        nbytes = 8 * record_size
        size = self.state_path.stat().st_size if self.state_path.exists() else 0
        with self.state_path.open("ab") as f:
            f.truncate(size - size % nbytes)
        self._state = self.state_path.open("ab")

    def append_state(self, record: np.ndarray) -> None:
        self._state.write(np.ascontiguousarray(record, dtype="<f8").tobytes())
        self._state.flush()

    def last_state(self, record_size: int) -> np.ndarray | None:
        """The last complete state record, or None."""
        nbytes = 8 * record_size
        size = self.state_path.stat().st_size if self.state_path.exists() else 0
        if size < nbytes:
            return None
        with self.state_path.open("rb") as f:
            f.seek((size // nbytes - 1) * nbytes)
            return np.frombuffer(f.read(nbytes), dtype="<f8").copy()

    def completed_cycles(self) -> int:
        """Cycles counted by the last complete state record (its first bench entry is the
        next cycle to run)."""
        size = self.state_path.stat().st_size if self.state_path.exists() else 0
        if size == 0:
            return 0
        manifest = self.read_manifest()
        rec = self.last_state(int(manifest["state_record_size"]))
        return 0 if rec is None else int(rec[int(manifest["state_head"])]) - 1

    def close_state(self) -> None:
        if getattr(self, "_state", None) is not None:
            self._state.close()
            self._state = None

    def read_manifest(self) -> dict:
        try:
            data = json.loads(self.manifest_path.read_text())
            if not isinstance(data, dict) or "state_record_size" not in data:
                raise ValueError("not the manifest of a run")
            return data
        except (OSError, ValueError) as exc:  # JSONDecodeError is a ValueError
            raise InputError.single(
                str(self.manifest_path),
                f"is damaged and cannot be read ({exc}); the run folder cannot be resumed: "
                "start a new run (its completed cycles stay in cycles.csv)",
            ) from None

    def journal_rows(self) -> int:
        """Complete rows in ``cycles.csv`` (a line cut by a crash is not counted)."""
        if not self.csv_path.exists():
            return 0
        with self.csv_path.open(newline="") as f:
            reader = csv.reader(f)
            next(reader, None)
            return sum(1 for row in reader if len(row) == len(COLUMNS))

    def write_manifest(self, data: dict) -> None:
        write_json_atomic(self.manifest_path, data)

    # --- traces ----------------------------------------------------------------
    def trace_path(self, cycle: int) -> Path:
        return self.traces / f"cycle-{cycle:06d}.parquet"

    def write_trace(self, cycle: int, columns: dict[str, np.ndarray]) -> Path:
        return self.write_trace_named(f"cycle-{cycle:06d}", columns)

    def write_trace_named(self, stem: str, columns: dict[str, np.ndarray]) -> Path:
        path = self.traces / f"{stem}.parquet"
        tmp = path.with_suffix(".parquet.tmp")
        pq.write_table(pa.table(columns), tmp, compression="zstd")
        os.replace(tmp, path)
        return path
