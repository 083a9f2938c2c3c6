"""The run folder on disk: never overwritten, one writer at a time, every completed cycle kept.

Layout::

    run.lock          held by the process writing the folder (who, since when)
    profile.yaml      the fully resolved profile
    manifest.json     versions, seed, start/end, status and why, one entry per session,
                      and the seal that a resume checks (profile hash, journal layout)
    journal.bin       the journal: the last cycles' rows and the state after each
    cycles.parts/     the per-cycle table in parquet parts, cycles.csv its text mirror
    cycles.parquet    the whole per-cycle table, written when the run ends
    summary.json      campaign aggregates and the acceptance verdict
    traces/           full time series of chosen cycles (cycle-000001.parquet, ...)

See :mod:`fatigue_bench.store.journal` for how the journal survives crashes.
"""

from __future__ import annotations

import re
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..profile.errors import InputError
from . import record as R
from .arrow import arrow, table_of
from .files import (
    FolderLock,
    atomic_writer,
    make_empty_folder,
    not_a_link,
    read_regular,
    write_atomic,
    write_json_atomic,
    writer_of,
)

if TYPE_CHECKING:
    import pandas as pd


#: the trace of the last cycle that watch draws (traces/live.parquet, replaced)
LIVE = "live"
_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")
#: what a run folder holds (none of it may be a link out of the folder)
RUN_FILES = (
    R.MANIFEST,
    R.PROFILE,
    R.JOURNAL,
    R.MIRROR,
    R.PARTS,
    R.TABLE,
    R.SUMMARY,
    "summary.md",
    "report.html",
    "figures",
    "traces",
)


def utc_now() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def safe_name(name: str) -> str:
    """A profile name as a folder name: no path separators, no control characters."""
    cleaned = _UNSAFE.sub("-", name).strip(".-") or "run"
    return cleaned[:80]


def new_run_dir(parent: Path, name: str) -> Path:
    """``parent/<name>-<UTC timestamp>``, with a suffix if that already exists."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    base = parent / f"{safe_name(name)}-{stamp}"
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f"{base.name}-{n}")
    return path


class RunFolder:
    """One run's folder, locked for writing while this object holds it."""

    def __init__(self, path: Path):
        self.path = path
        self.manifest_path = path / R.MANIFEST
        self.profile_path = path / R.PROFILE
        self.summary_path = path / R.SUMMARY
        self.parquet_path = path / R.TABLE
        self.csv_path = path / R.MIRROR
        self.traces = path / R.TRACES
        self.lock = FolderLock(path)

    @classmethod
    def create(cls, path: Path, command: str = "") -> RunFolder:
        """A new run folder at ``path`` (absent or empty), locked."""
        folder = cls(path)
        if path.is_dir() and folder.lock.path.exists():
            folder.lock.acquire(command, utc_now())  # refuses while another writer holds it
            folder.lock.release()
        resumable = R.is_run_folder(path)
        hint = "choose another --out" + (
            f", or continue that run with --resume {path}" if resumable else ""
        )
        make_empty_folder(path, "run folder", hint)
        folder.lock.acquire(command, utc_now())
        leftover = [p.name for p in path.iterdir() if p.name != folder.lock.path.name]
        if leftover:  # another process created it in the meantime
            folder.lock.release()
            raise InputError.single(str(path), "was filled by another process meanwhile")
        folder.traces.mkdir()
        return folder

    @classmethod
    def open(cls, path: Path) -> RunFolder:
        """An existing run folder, to read (:meth:`read`): nothing is locked or written."""
        return cls(path)

    def read(self, finished: bool = False) -> R.RunRecord:
        """The folder's :class:`~fatigue_bench.store.record.RunRecord` (``finished``: refuse a
        run that has not written its end), or an :class:`InputError` saying what it is not."""
        path = self.path
        if R.is_sweep_folder(path):
            raise InputError.single(
                str(path),
                f"is a sweep folder, not a run: 'fatigue-bench sweep' wrote its report, "
                f"{path / 'report.html'}; each variant's run folder is under {path / 'variants'}",
            )
        need = [R.MANIFEST, R.PROFILE, *(R.FINISHED_OUTPUTS if finished else ())]
        missing = [n for n in need if not (path / n).is_file()]
        if not path.is_dir() or missing:
            raise InputError.single(
                str(path),
                "is not a run folder written by 'fatigue-bench run'"
                + (f" ({', '.join(missing)} missing)" if path.is_dir() else ""),
            )
        try:
            summary = R.read_summary(self.summary_path)
            text = read_regular(self.profile_path).decode()
        except (OSError, ValueError) as exc:
            raise InputError.single(str(path), f"cannot be read: {exc}") from None
        return R.RunRecord(path, self.read_manifest(), summary, text, writer_of(path))

    def missing_outputs(self) -> list[str]:
        """What a finished run lacks of its outputs (lost since: written again on resume)."""
        return [n for n in R.FINISHED_OUTPUTS if not (self.path / n).is_file()]

    @classmethod
    def take(cls, path: Path, command: str = "") -> RunFolder:
        """An existing run folder, locked for resuming (refused while another writer has it)."""
        folder = cls(path)
        for need in (folder.manifest_path, folder.profile_path):
            if not need.is_file():
                raise InputError.single(
                    str(path),
                    f"is not a resumable run folder: {need.name} is missing "
                    "(give a folder written by 'fatigue-bench run')",
                )
        folder.lock.acquire(command, utc_now())
        try:
            for name in RUN_FILES:
                not_a_link(path / name)  # nothing of the folder is written through a link
            folder.traces.mkdir(exist_ok=True)
            folder.read_manifest(sealed=True)  # refuses a damaged one
        except BaseException:
            folder.lock.release(restore=True)
            raise
        return folder

    def close(self, refused: bool = False) -> None:
        """Let go of the folder (``refused``: nothing was written, the lock file says again
        who wrote the folder last)."""
        self.lock.release(restore=refused)

    # --- metadata ----------------------------------------------------------------
    def read_manifest(self, sealed: bool = False) -> R.Manifest:
        try:
            raw = read_regular(self.manifest_path)
        except (OSError, ValueError) as exc:
            raise InputError.single(
                str(self.manifest_path),
                f"is damaged or from an older fatigue-bench and cannot be read ({exc}); the "
                "run folder cannot be resumed: start a new run (its completed cycles stay in "
                "cycles.csv)",
            ) from None
        return R.parse_manifest(raw, self.manifest_path, sealed)

    def write_manifest(self, manifest: R.Manifest) -> None:
        write_json_atomic(self.manifest_path, manifest.dump())

    def write_summary(self, summary: R.Summary) -> None:
        write_json_atomic(self.summary_path, summary.dump())

    def read_limits(self) -> dict:
        """The acceptance limits of the folder's stored profile ({} without one)."""
        try:
            text = read_regular(self.profile_path).decode()
        except (OSError, ValueError):
            return {}
        return R.limits_of(R.profile_of(text))

    def trace_names(self) -> list[str]:
        return sorted(p.name for p in self.traces.glob("cycle-*.parquet"))

    def write_profile(self, text: str) -> None:
        write_atomic(self.profile_path, text.encode())

    # --- traces ------------------------------------------------------------------
    def trace_path(self, cycle: int) -> Path:
        return self.traces / f"cycle-{cycle:06d}.parquet"

    def write_trace(self, cycle: int, columns: dict[str, np.ndarray]) -> Path:
        return self.write_trace_named(f"cycle-{cycle:06d}", columns)

    def write_trace_named(self, stem: str, columns: dict[str, np.ndarray]) -> Path:
        path = self.traces / f"{stem}.parquet"
        with atomic_writer(path, fsync=False) as f:
            arrow()[1].write_table(table_of(columns), f, compression="zstd")
        return path

    def write_live(self, cycle: int, columns: dict[str, np.ndarray]) -> Path:
        """The last cycle's live trace (``watch`` draws it): one file, replaced."""
        return self.write_trace_named(LIVE, {"cycle": np.full(len(columns["t_s"]), cycle),
                                             **columns})  # fmt: skip

    def read_live(self) -> pd.DataFrame | None:
        import pandas as pd  # here: a run imports this module before its first cycle

        path = self.traces / f"{LIVE}.parquet"
        return pd.read_parquet(path) if path.is_file() else None

    def remove_trace(self, cycle: int) -> None:
        self.trace_path(cycle).unlink(missing_ok=True)
