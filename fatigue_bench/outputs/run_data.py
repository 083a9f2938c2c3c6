"""A run folder as the reports read it: manifest, summary, table, traces, resolved profile.

Everything is read from what the folder stores, so a report can be rebuilt at any time
without re-running, and a partial or interrupted run gets a report that says so.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ..profile.errors import InputError
from ..store.record import Manifest, RunRecord, Summary
from ..store.rundir import RunFolder
from . import plots

VERDICT = {
    "completed": ("pass", "Completed: every cycle passed its acceptance limits"),
    "failed-acceptance": ("fail", "Completed, but failed acceptance"),
    "interrupted": ("partial", "Interrupted: a partial run"),
    "aborted": ("partial", "Aborted: a partial run"),
    "running": ("partial", "Still running, or stopped without closing (a crash): a partial run"),
}


@dataclass
class RunData:
    """A finished run as the reports read it: its record and its per-cycle table."""

    record: RunRecord
    table: pd.DataFrame

    @property
    def path(self) -> Path:
        return self.record.path

    @property
    def manifest(self) -> Manifest:
        return self.record.manifest

    @property
    def summary(self) -> Summary:
        return self.record.summary

    @property
    def profile_text(self) -> str:
        return self.record.profile_text

    @property
    def writer(self) -> str:
        """The process writing the run as it was read ('': none)."""
        return self.record.writer

    @property
    def verdict(self) -> tuple[str, str]:
        """The run's standing: a CSS class and its words (a run still being written says
        so, whatever its last summary says)."""
        if self.writer:
            return ("partial", f"In progress: drawn while {self.writer} writes the run; draw "
                    "the report again when it ends")  # fmt: skip
        return VERDICT.get(self.manifest.status, VERDICT["running"])

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def contact_label(self) -> str:
        """What the traces' contact force is: the simulation's truth or a bench's load cell."""
        plant = self.manifest.plant
        if plant == "simulated":
            return plots.TRUE_CONTACT
        return "load cell" if plant.startswith("udp://") else "contact force (from the plant)"

    @property
    def limits(self) -> dict[str, dict]:
        return {
            k: {"min": v["min"], "max": v["max"]}
            for k, v in self.summary.acceptance["limits"].items()
        }


def load_run(path: Path) -> RunData:
    """Read a run folder (raises :class:`InputError` if it is not one). A run still being
    written, or whose writer died before its end, is read as far as its cycles go, with a
    summary of those cycles: its report says it is partial."""
    folder = RunFolder.open(path)
    try:
        record = folder.read(finished=True)
    except InputError:
        record = folder.read()  # not a run folder at all: this raises too
        if record.summary is not None and record.manifest.status != "running":
            raise
    try:
        table = record.table()
    except (OSError, ValueError) as exc:
        raise InputError.single(str(path), f"cannot be read: {exc}") from None
    if record.summary is None or record.manifest.status == "running":
        if not len(table):
            raise InputError.single(str(path), "has no completed cycle yet: nothing to report")
        record.summary = _partial_summary(record, table)
    return RunData(record, table)


def _partial_summary(record: RunRecord, table: pd.DataFrame) -> Summary:
    """The summary of the cycles a run has completed so far (it wrote none of its own)."""
    from ..campaign.acceptance import verdict
    from ..store.summary import aggregates

    limits = record.limits
    done, planned = int(table["cycle"].max()), record.manifest.planned_cycles
    return Summary(
        profile=record.manifest.profile, status=record.manifest.status,
        completed_cycles=done, planned_cycles=planned, partial=True,
        statistics=aggregates(table, {n: (lim.min, lim.max) for n, lim in limits.items()}),
        acceptance=verdict(table, limits),
        notes=[f"a partial report: {done} of {planned} cycles, drawn from the cycles the run "
               "completed (it has not written its end: still running, or its process died)"],
    )  # fmt: skip


def report_cycles(run: RunData) -> list[int]:
    """Cycles whose figures the report shows: first, last, worst, and listed ones."""
    traced = set(run.record.traced_cycles())
    done = run.summary.completed_cycles
    want = [1, done, run.summary.worst.cycle if run.summary.worst else 0]
    want += list((run.record.profile.get("campaign") or {}).get("trace_cycles") or [])
    out = []
    for c in want:
        if c in traced and c not in out:
            out.append(c)
    return out


def _u_max(run: RunData) -> float:
    return float(run.record.profile["bench"]["valve"]["u_max_v"])


def writable_dir(path: Path) -> Path:
    """``path``, created with its parents, or an :class:`InputError` that says why not."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError.single(str(path), f"cannot be created: {exc.strerror or exc}") from None
    return path
