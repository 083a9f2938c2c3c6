"""The one host loop of the driver tier: a lab's :class:`~.sampleio.SampleIO` at the
profile's period, under the shared controller step.

:class:`DriverBench` is a bench backend. For a whole session a thread of its own runs
the period on an absolute clock: read the driver, run the controller step on the row
due (a cycle's, a homing move's, or between them the last row of the last job, so that
the bench is held at rest under control while the runner writes a cycle away; 0 V
before the first job), check the safety limits on the same signals, write the command,
record. A second thread watches it: a driver call that blocks for longer than
``BLOCK_S`` sends the bench to its safe state at once. A driver that
raises, a breached limit or a low supply does the same, and the cycle ends in a
:class:`~fatigue_bench.campaign.backend.BenchStop`: the run ends with exit code 3, every
completed cycle kept, the cycle's samples so far kept as its partial trace.

It runs in the interpreter: its timing is the interpreter's (the thread switch interval
is set to 0.2 ms for the session). Where the period must hold under any load, let a
device run the step (the link's device-executed sessions).
"""

from __future__ import annotations

import sys
import threading
import time

import numpy as np

from ..campaign.backend import Bench, BenchStop, BenchUnavailable
from ..control.controller import Controller
from ..control.layout import REF, R, S
from ..control.record import REC, clear_truth, record_sample
from ..control.step import controller_step
from ..profile.schema import Profile
from .homing import homing_rows, longest_homing
from .limits import breach, breach_text, limit_values
from .sampleio import SUPPLY_LOW, SampleIO

#: a driver call that has not returned after this long (s): the safe state (a loop in the
#: interpreter is itself stalled for tens of ms now and then on a loaded machine: that is
#: late commands, counted, not a driver that blocks)
BLOCK_S = 0.2
#: the loop sleeps to this long before a period starts, then spins (a sleep overshoots)
SPIN_NS = 200_000
SWITCH_INTERVAL_S = 2e-4


class DriverStop(BenchStop):
    """The driver raised or blocked, a safety limit broke, or the supply is low; the bench
    is in its safe state."""


def _sleep_until(t_ns: int) -> None:
    while (left := t_ns - time.perf_counter_ns()) > 0:
        if left > SPIN_NS:
            time.sleep((left - SPIN_NS) / 1e9)


class DriverBench(Bench):
    """A bench whose DAQ the host drives through ``driver`` (an installed ``name``)."""

    knows_truth = False

    def __init__(self, profile: Profile, driver: SampleIO, name: str):
        self.profile, self.io, self.kind = profile, driver, name
        self.lim = limit_values(profile.safety)
        self.period_ns = round(profile.control.sample_period_s * 1e9)
        self.session_notes: dict = {}
        self._stop: tuple[str, int] | None = None
        self._threads: list[threading.Thread] = []
        self._quit = False
        self._safe_hold = False

    # --- the session -------------------------------------------------------------------
    def connect(self, controller: Controller) -> None:
        try:
            self.io.open(self.period_ns / 1e9)
        except Exception as exc:  # a lab's driver: whatever it raises, the run does not start
            raise BenchUnavailable(f"the driver '{self.kind}' did not open: {exc}") from None
        dt = controller.reference.dt
        cap = max(controller.reference.n, longest_homing(controller.refs[0], self.profile, dt))
        self.rows, self.record = np.zeros((cap, REF.size)), np.zeros((cap, REC.size))
        clear_truth(self.record)
        self.arrivals, self.late = np.zeros(cap, np.int64), np.zeros(cap, bool)
        self.ctl, self.st = controller, controller.st.copy()
        self.rest: np.ndarray | None = None  # None: 0 V until the first job
        self.meas = np.full(4, np.nan)
        self._job_n, self._k, self._call = 0, 0, 0  # _call: when the driver call began (0: none)
        self._done = threading.Event()
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        self.session_notes = {"scheduling": f"the interpreter, switch interval "
                              f"{SWITCH_INTERVAL_S * 1e3:g} ms", "driver": self.kind}  # fmt: skip
        for target in (self._serve, self._watch):
            t = threading.Thread(target=target, name=f"driver-{target.__name__}", daemon=True)
            t.start()
            self._threads.append(t)

    def _halt(self, why: str) -> None:
        """The safe state, and why the session stops (the first reason stands)."""
        try:
            self.io.safe_state()
        finally:
            if self._stop is None:
                self._stop = (why, self._k if self._job_n else -1)
            self._done.set()

    def _serve(self) -> None:
        """Long because it is the tier's one real-time loop, in the order of a period:
        sleep to the period, read, step, check, write, record; split up, that timeline
        would be scattered over functions."""
        t_next, c, p_nom = time.perf_counter_ns(), self.ctl.c, self.ctl.p_nom
        while not self._quit and self._stop is None:
            t_next += self.period_ns
            _sleep_until(t_next)
            t_read = time.perf_counter_ns()
            try:
                self._call = t_read
                raw, status = self.io.read()
                self._call = 0
                self.meas[:] = raw
                n, k = self._job_n, self._k
                if self._safe_hold:  # fatigue-bench pause, safe-state: 0 V (the safe state's
                    self._call = time.perf_counter_ns()  # volts) every period, read on
                    self.io.write(0.0)
                    self._call = 0
                    continue
                row = self.rows[k] if k < n else self.rest
                u = 0.0 if row is None else controller_step(self.st, self.meas, row, c, p_nom)
                code, value = (0, 0.0) if row is None else breach(
                    self.lim, self.meas, row[R.y_d], self.st[S.mode] < 0.5)  # fmt: skip
                if code or status & SUPPLY_LOW:
                    why = breach_text(code, value, self.profile.safety) if code else (
                        "the driver reports the supply pressure low")  # fmt: skip
                    self._halt(why)
                    return
                self._call = time.perf_counter_ns()
                self.io.write(u)
                self._call = 0
            except Exception as exc:  # whatever a lab's driver raises: the safe state
                self._halt(f"the driver '{self.kind}' raised {type(exc).__name__}: {exc}")
                return
            if k < n:
                record_sample(self.record[k], self.meas, u, self.st, c)
                self.arrivals[k] = t_read
                self.late[k] = time.perf_counter_ns() - t_read > 0.8 * self.period_ns
                self._k = k + 1
                if k + 1 == n:
                    self.rest = self.rows[n - 1].copy()
                    self._done.set()

    def _watch(self) -> None:
        """The loop's watchdog: a driver call that blocks sends the bench to its safe state."""
        while not self._quit and self._stop is None:
            time.sleep(0.01)
            began = self._call
            stalled = time.perf_counter_ns() - began if began else 0
            if stalled > BLOCK_S * 1e9:
                self._halt(f"the driver '{self.kind}' blocked in a call for more than "
                           f"{BLOCK_S:g} s ({stalled / 1e6:.0f} ms so far)")  # fmt: skip

    def _run(self, rows: np.ndarray, where: str) -> int:
        """Post ``rows`` to the loop and wait until they have run; their count."""
        self._check(where)
        self._done.clear()
        n = len(rows)
        self.rows[:n] = rows
        self._k, self._job_n = 0, n  # the loop starts on them at its next period
        while not self._done.wait(0.05):
            pass
        self._check(where)
        return n

    def _check(self, where: str) -> None:
        if self._stop is not None:
            why, k = self._stop
            at = f"sample {k}: " if k >= 0 and where else ""
            raise DriverStop(f"{where}{at}{why}", samples=max(k, 0) if at else 0)

    # --- the contract ------------------------------------------------------------------
    def home(self, controller: Controller) -> dict:
        self.st[:] = controller.st
        t0 = time.monotonic()
        while not np.isfinite(self.meas[0]) and time.monotonic() - t0 < 5.0:
            self._check("homing: ")
            time.sleep(0.002)
        y0 = float(self.meas[0])
        rows = homing_rows(controller.refs[0], y0, self.profile, controller.reference.dt)
        self._run(rows, "homing to the start position: ")
        controller.st[:] = self.st
        return {"from_m": y0, "to_m": float(controller.refs[0][R.y_d]),
                "duration_s": len(rows) * controller.reference.dt}  # fmt: skip

    def hold(self, controller: Controller, mode: str, released) -> dict:
        """``fatigue-bench pause``, between two cycles: ``under-control``, the loop goes on
        holding the last row of the cycle, as between any two cycles; ``safe-state``, 0 V
        written every period (the driver's safe state, which it may latch, is kept for a
        stop), homed again once released."""
        self._safe_hold = mode == "safe-state"
        try:
            while not released():
                self._check("")
                time.sleep(0.05)
        finally:
            self._safe_hold = False
        self._check("")
        return {"homing": self.home(controller)} if mode == "safe-state" else {}

    def run_cycle(self, cycle: int, controller: Controller, record: np.ndarray) -> dict:
        try:
            n = self._run(controller.refs, f"at cycle {cycle}, ")
        except DriverStop:
            record[: self._k] = self.record[: self._k]
            raise
        record[:n] = self.record[:n]
        controller.st[:] = self.st
        jitter = np.abs(np.diff(self.arrivals[:n]) - self.period_ns) / 1e3
        return {"jitter_p50_us": float(np.percentile(jitter, 50)),
                "jitter_p99_us": float(np.percentile(jitter, 99)),
                "jitter_max_us": float(jitter.max()),
                "late_commands": float(self.late[:n].sum())}  # fmt: skip

    def close(self) -> None:
        self._quit = True
        for t in self._threads:
            t.join(timeout=BLOCK_S + 1.0)
        try:
            self.io.safe_state()
            self.io.close()
        finally:
            sys.setswitchinterval(getattr(self, "_switch", sys.getswitchinterval()))
