"""Run a campaign into a run folder: cycle after cycle, journalled, resumable.

The runner owns the campaign, the same way for every bench: it makes the controller,
hands it to the bench backend for each cycle, measures the cycle from its recorded
signals, judges it against the profile's limits, detects a specimen's failure, applies
learning, and journals the cycle. It knows nothing of the terminal: the caller passes
``on_cycle`` for progress and ``should_stop`` for signals.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..control.controller import Controller
from ..control.record import REC_NAMES
from ..fatigue.counting import RESIDUE_MAX
from ..profile.schema import Profile
from ..spec.statistics import STATISTICS
from .acceptance import Violation, cycle_violations
from .backend import BenchBackend, BenchStop
from .finish import (
    ABORTED,
    COMPLETED,
    FAILED_ACCEPTANCE,
    INTERRUPTED,
    RunOutcome,
    disk_reason,
    end_of_test,
    finalize,
)
from .journal import COLUMNS, END_RUNNING, HEAD, H, Journal, JournalLayout
from .loop import CycleLoop
from .rundir import RunFolder
from .schedule import traced_cycles


@dataclass
class Progress:
    """What the display needs after each cycle."""

    done: int
    planned: int
    first_cycle: int
    started: float
    worst_name: str
    worst_value: float = float("nan")
    worst_cycle: int = 0
    failing: int = 0
    last: dict = field(default_factory=dict)
    new_violations: list[Violation] = field(default_factory=list)


def trace_columns(controller: Controller, record: np.ndarray, n: int | None = None) -> dict:
    """The trace of a cycle: references and recorded signals (the first ``n`` samples)."""
    ref, fsr = controller.reference, controller.force_reference
    n = ref.n if n is None else n
    cols = {
        "t_s": ref.t,
        "y_d_m": ref.y_d,
        "v_d_m_s": ref.v_d,
        "a_d_m_s2": ref.a_d,
        "j_d_m_s3": ref.j_d,
        "f_d_n": ref.f_d,
        "p_pd_pa": fsr.p_pd,
        "p_nd_pa": fsr.p_nd,
        "u_d_v": fsr.u_d,
    }
    cols = {k: np.asarray(v[:n]) for k, v in cols.items()}
    for i, name in enumerate(REC_NAMES):
        cols[name] = record[:n, i].copy()
    return cols


def journal_layout(controller: Controller, bench: BenchBackend) -> JournalLayout:
    return JournalLayout(controller.snapshot_size, bench.snapshot_size)


def worse(name: str, value: float, than: float) -> bool:
    """Whether ``value`` of statistic ``name`` is worse than ``than`` (NaN never is)."""
    if math.isnan(value):
        return False
    if math.isnan(than):
        return True
    if STATISTICS[name].signed:
        return abs(value) > abs(than)
    return value > than


class CampaignRunner:
    """Runs cycles of ``profile`` on ``bench`` into ``folder`` (prepared by the session)."""

    def __init__(
        self,
        profile: Profile,
        folder: RunFolder,
        bench: BenchBackend,
        controller: Controller,
        journal: Journal,
        manifest: dict,
        head: np.ndarray,
        next_cycle: int,
        planned: int,
    ):
        self.profile = profile
        self.folder = folder
        self.bench = bench
        self.controller = controller
        self.loop = CycleLoop(profile, bench, controller)
        self.loop.reference_stiffness = float(head[H.reference_stiffness])
        self.loop.miner_closed = float(head[H.miner_closed])
        residue = head[HEAD.slice("residue")][: int(head[H.residue_count])]
        self.loop.rainflow.residue = residue.copy()
        self.journal = journal
        self.manifest = manifest
        self.head = head.copy()
        self.next_cycle = next_cycle
        self.planned = planned
        self.worst_name = profile.campaign.worst_statistic
        self.scheduled = traced_cycles(
            planned,
            profile.campaign.trace_schedule,
            profile.campaign.trace_cycles,
            profile.campaign.trace_every,
        )

    def _cycle(self, n: int) -> tuple[dict, list[Violation], str]:
        ctl, h = self.controller, self.head
        stats = self.loop.run_cycle(n)
        h[H.reference_stiffness] = self.loop.reference_stiffness
        h[H.miner_closed] = self.loop.miner_closed
        residue = self.loop.rainflow.residue
        h[H.residue_count] = residue.size
        h[HEAD.slice("residue")] = np.pad(residue, (0, RESIDUE_MAX - residue.size))
        violations = cycle_violations(stats, self.profile.acceptance)
        code, why = end_of_test(self.profile, stats, violations)
        h[H.end_code] = code
        h[H.failing_cycles] += bool(violations)
        value = stats[self.worst_name]
        new_worst = worse(self.worst_name, value, h[H.worst_value])
        old_worst = int(h[H.worst_cycle])
        if new_worst:
            h[H.worst_cycle], h[H.worst_value] = n, value
        if n in self.scheduled or new_worst or code != END_RUNNING:
            self.folder.write_trace(n, trace_columns(ctl, self.loop.record))
        row = np.array([stats[c] for c in COLUMNS], dtype=float)
        self.journal.append(n, row, h, ctl.snapshot(), self.bench.snapshot())
        if new_worst and old_worst and old_worst not in self.scheduled:
            self.folder.remove_trace(old_worst)
        return stats, violations, why

    # --- the loop -------------------------------------------------------------------
    def run(
        self,
        should_stop: Callable[[], bool] = lambda: False,
        on_cycle: Callable[[Progress], None] | None = None,
    ) -> RunOutcome:
        h = self.head
        prog = Progress(
            self.next_cycle - 1,
            self.planned,
            self.next_cycle,
            time.perf_counter(),
            self.worst_name,
            h[H.worst_value],
            int(h[H.worst_cycle]),
            int(h[H.failing_cycles]),
        )
        status, reason = COMPLETED, ""
        try:
            if self.next_cycle <= self.planned and h[H.end_code] == END_RUNNING:
                session = self.manifest["sessions"][-1]
                session.update(getattr(self.bench, "session_notes", None) or {})
                homing = self.bench.home(self.controller)
                if homing:
                    session["homing"] = homing
            while self.next_cycle <= self.planned and h[H.end_code] == END_RUNNING:
                if should_stop():
                    status, reason = INTERRUPTED, "interrupted by a signal (Ctrl-C or SIGTERM)"
                    break
                n = self.next_cycle
                stats, violations, _ = self._cycle(n)
                self.next_cycle += 1
                prog.done, prog.last, prog.new_violations = n, stats, violations
                prog.worst_value, prog.worst_cycle = h[H.worst_value], int(h[H.worst_cycle])
                prog.failing = int(h[H.failing_cycles])
                if on_cycle is not None:
                    on_cycle(prog)
        except BenchStop as stop:
            status, reason = ABORTED, f"{type(stop).__name__}: {stop}"
            if stop.samples:
                cols = trace_columns(self.controller, self.loop.record, stop.samples)
                self.folder.write_trace_named(f"cycle-{self.next_cycle:06d}-partial", cols)
        except OSError as exc:
            status, reason = ABORTED, disk_reason(exc)
        except Exception as exc:  # keep every completed cycle, say why, allow resume
            status, reason = ABORTED, f"{type(exc).__name__}: {exc}"
        finally:
            self.journal.close()
            self.bench.close()  # a real bench: ask it for its safe state
        return finalize(
            self.folder, self.journal, self.profile, self.manifest, self.planned, status, reason
        )


__all__ = [
    "ABORTED",
    "COMPLETED",
    "FAILED_ACCEPTANCE",
    "HEAD",
    "INTERRUPTED",
    "CampaignRunner",
    "Progress",
    "RunOutcome",
    "trace_columns",
]
