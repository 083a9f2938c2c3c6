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
from ..control.record import REC_NAMES, live_columns
from ..profile.schema import Profile
from ..spec.statistics import STATISTICS
from ..store.hold_request import asked, release
from ..store.journal import COLUMNS, Journal, JournalLayout
from ..store.record import Manifest
from ..store.rundir import RunFolder
from ..store.trace_schedule import traced_cycles
from .acceptance import cycle_violations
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
from .hold import hold_here
from .loop import CycleLoop
from .state import HEAD, CampaignState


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
    return JournalLayout(controller.snapshot_size, bench.snapshot_size, HEAD)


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
        manifest: Manifest,
        state: CampaignState,
        next_cycle: int,
        planned: int,
    ):
        self.profile = profile
        self.folder = folder
        self.bench = bench
        self.controller = controller
        self.loop = CycleLoop(profile, bench, controller)
        self.loop.restore_state(state.loop)
        self.journal = journal
        self.manifest = manifest
        self.state = state
        self.next_cycle = next_cycle
        self.planned = planned
        self.worst_name = profile.campaign.worst_statistic
        self._live_at = 0.0
        self.scheduled = traced_cycles(
            planned,
            profile.campaign.trace_schedule,
            profile.campaign.trace_cycles,
            profile.campaign.trace_every,
        )

    def _cycle(self, n: int) -> dict:
        s = self.state
        stats = self.loop.run_cycle(n)
        s.loop = self.loop.loop_state()
        violations = cycle_violations(stats, self.profile.acceptance)
        s.end, _ = end_of_test(self.profile, stats, violations)
        s.failing_cycles += bool(violations)
        value = stats[self.worst_name]
        new_worst = worse(self.worst_name, value, s.worst_value)
        old_worst = s.worst_cycle
        if new_worst:
            s.worst_cycle, s.worst_value = n, value
        if n in self.scheduled or new_worst or not s.running:
            self.folder.write_trace(n, trace_columns(self.controller, self.loop.record))
        row = np.array([stats[c] for c in COLUMNS], dtype=float)
        snap = self.loop.snapshot()
        self.journal.append(n, row, s.to_array(), snap.controller, snap.bench)
        if time.monotonic() >= self._live_at:  # watch's live loop: at most once a second
            self._live_at = time.monotonic() + 1.0
            t = self.controller.reference.t
            self.folder.write_live(n, live_columns(t, self.loop.record))
        if new_worst and old_worst and old_worst not in self.scheduled:
            self.folder.remove_trace(old_worst)
        return stats

    # --- the loop -------------------------------------------------------------------
    def run(
        self,
        should_stop: Callable[[], bool] = lambda: False,
        on_cycle: Callable[[Progress], None] | None = None,
    ) -> RunOutcome:
        s = self.state
        prog = Progress(
            self.next_cycle - 1,
            self.planned,
            self.next_cycle,
            time.perf_counter(),
            self.worst_name,
            s.worst_value,
            s.worst_cycle,
            s.failing_cycles,
        )
        status, reason = COMPLETED, ""
        try:
            if self.next_cycle <= self.planned and s.running:
                session = self.manifest.session
                for key, value in (getattr(self.bench, "session_notes", None) or {}).items():
                    setattr(session, key, value)
                homing = self.bench.home(self.controller)
                if homing:
                    session.homing = homing
            while self.next_cycle <= self.planned and s.running:
                if asked(self.folder.path):  # fatigue-bench pause: held, then on
                    hold_here(self, should_stop)
                if should_stop():
                    status, reason = INTERRUPTED, "interrupted by a signal (Ctrl-C or SIGTERM)"
                    break
                n = self.next_cycle
                stats = self._cycle(n)
                self.next_cycle += 1
                prog.done, prog.last = n, stats
                prog.worst_value, prog.worst_cycle = s.worst_value, s.worst_cycle
                prog.failing = s.failing_cycles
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
            release(self.folder.path)  # a hold belongs to this process, not to a resume
            self.journal.close()
            self.bench.close()  # a real bench: ask it for its safe state
        return finalize(
            self.folder, self.journal, self.profile, self.manifest, self.planned, status, reason
        )


__all__ = ["ABORTED", "COMPLETED", "FAILED_ACCEPTANCE", "INTERRUPTED", "CampaignRunner",
           "Progress", "RunOutcome", "trace_columns"]  # fmt: skip
