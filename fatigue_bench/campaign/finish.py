"""How a campaign ends, and writing its end: the table, the summary, the final manifest.

:func:`finalize` depends only on the run folder and its journal, so it is idempotent: a
run killed after its last cycle, or that found the disk full at its last write, is
finished by ``--resume``, with the same result.
"""

from __future__ import annotations

import errno
import math
from dataclasses import dataclass
from pathlib import Path

from ..plant.specimen import failure_reason
from ..profile.schema import Profile
from ..store.arrow import columns_of
from ..store.journal import Journal
from ..store.record import End, Manifest, Summary, Worst
from ..store.rundir import RunFolder, utc_now
from ..store.summary import aggregates_of_file
from .acceptance import Violation, cycle_violations, verdict
from .notes import is_paper_benchmark, load_notes
from .state import CampaignState, EndCode
from .test_record import test_record

COMPLETED, FAILED_ACCEPTANCE, INTERRUPTED, ABORTED = (
    "completed",
    "failed-acceptance",
    "interrupted",
    "aborted",
)


@dataclass
class RunOutcome:
    status: str
    reason: str
    folder: Path
    completed: int
    planned: int
    verdict: dict
    summary: Summary


def disk_reason(exc: OSError) -> str:
    if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
        return (
            f"the disk is full ({exc.strerror}) writing {exc.filename or 'the run folder'}: "
            "free some space and resume"
        )
    return f"{type(exc).__name__}: {exc}"


class FinishError(RuntimeError):
    """The run's end could not be written (a full disk): resume to finish it."""


def end_of_test(profile: Profile, stats: dict, violations: list[Violation]) -> tuple[EndCode, str]:
    """Whether a cycle ends the test, and why: a specimen's failure (judged on the
    measured stiffness and load, on any bench), or a limit whose action is stop."""
    s = profile.bench.structure
    if s.kind == "specimen":
        why = failure_reason(
            stats["stiffness_ratio"],
            stats["force_peak_n"],
            profile.references.force.plateau_n,
            s.damage.failure_stiffness_ratio,
            s.damage.failure_load_ratio,
        )
        if why:
            return EndCode.SPECIMEN_FAILURE, why
    stops = [v for v in violations if profile.acceptance[v.statistic].action == "stop"]
    if stops:
        v = stops[0]
        return (
            EndCode.LIMIT_STOP,
            f"{v.statistic} = {v.value:.4g} breaks its limit {v.limit} (action: stop)",
        )
    runout = profile.specimen.runout_cycles
    if runout is not None and stats["cycle"] >= runout:
        return EndCode.RUNOUT, f"run-out: {int(stats['cycle'])} cycles without failure"
    return EndCode.RUNNING, ""


def _ending(journal: Journal, profile: Profile, planned: int, done: int, status, reason):
    """How the campaign ended: ``(end, status, reason)`` from the journal's last record."""
    last = journal.last_row()
    state = CampaignState.from_array(journal.head)
    if not state.running and last is not None:
        _, why = end_of_test(profile, last, cycle_violations(last, profile.acceptance))
        end = {"how": state.end.how, "cycle": int(last["cycle"]), "reason": why}
        if status == COMPLETED:
            reason = f"{why} at cycle {end['cycle']}"
    elif status == COMPLETED and done >= planned:
        reason_done = f"the planned {planned} cycles completed"
        if profile.bench.structure.kind == "specimen":
            # not a run-out: E466 and E739 count a run-out against a count fixed in advance
            reason_done += (" without failure (no run-out count stated: "
                            "specimen.runout_cycles)")  # fmt: skip
        end = {"how": "completed", "cycle": done, "reason": reason_done}
    else:
        end = {"how": status, "cycle": done, "reason": reason}
    return end, status, reason


def _summary(folder, journal, profile, planned, done, status, end, ver, sessions) -> Summary:
    state = CampaignState.from_array(journal.head)
    judged = {n: (lim.min, lim.max) for n, lim in profile.acceptance.items()}
    statistics = aggregates_of_file(folder.parquet_path, judged)
    worst_value = state.worst_value
    return Summary(
        profile=profile.name,
        status=status,
        end=End(**end),
        completed_cycles=done,
        planned_cycles=planned,
        partial=bool(done < planned and state.running),
        worst=Worst(
            statistic=profile.campaign.worst_statistic,
            cycle=state.worst_cycle,
            value=worst_value if math.isfinite(worst_value) else None,
        ),
        statistics=statistics,
        acceptance=ver,
        notes=load_notes(profile, statistics),
        paper_benchmark=is_paper_benchmark(profile),
        traces=folder.trace_names(),
        test_record=test_record(profile, statistics, ver, end, done, status, _cycle_s(profile),
                                sessions),
    )


def _cycle_s(profile: Profile) -> float:
    from .assembly import cycle_reference

    ref = cycle_reference(profile)
    return ref.n * ref.dt


def finalize(
    folder: RunFolder,
    journal: Journal,
    profile: Profile,
    manifest: Manifest,
    planned: int,
    status: str,
    reason: str,
):
    """Write the per-cycle table, the summary and the final manifest; the outcome."""
    try:
        done = journal.write_table(folder.parquet_path)
        columns = ["cycle", "in_contact_part", *profile.acceptance]
        table = columns_of(folder.parquet_path, columns)
        ver = verdict(table, profile.acceptance)
        end, status, reason = _ending(journal, profile, planned, done, status, reason)
        if status == COMPLETED and not ver["passed"]:
            status = FAILED_ACCEPTANCE
            fail = f"{ver['failing_cycles']} of {done} cycles fail the acceptance limits"
            reason = f"{reason}; {fail}" if reason else fail
        now, m = utc_now(), manifest
        m.session.ended_utc, m.session.to_cycle, m.session.status = now, done, status
        summary = _summary(folder, journal, profile, planned, done, status, end, ver,
                           m.sessions)  # fmt: skip
        folder.write_summary(summary)
        m.status, m.reason, m.completed_cycles, m.ended_utc = status, reason, done, now
        m.end, m.test_record, m.planned_cycles = summary.end, summary.test_record, planned
        folder.write_manifest(manifest)
    except OSError as exc:
        raise FinishError(
            f"the run's end could not be written ({disk_reason(exc)}); every completed cycle is "
            f"kept: once that is fixed, 'fatigue-bench run --resume {folder.path}' finishes it"
        ) from None
    return RunOutcome(status, reason, folder.path, done, planned, ver, summary)
