"""The host side of a device-executed session: send each job ahead, supervise, replay.

:class:`DeviceExecutedBench` (``--plant udp://HOST:PORT?executes=device``) is for a
bench whose device runs the shared controller step itself: the per-sample path is then
the device's alone, and the host's timing only has to keep up with a heartbeat every
10 ms. For each cycle (and for the homing move) the host sends the job (the profile's
safety limits, the controller's constants, the reference rows; the controller's state
for the first job of a session), starts it, and supervises: heartbeats, resends of the
telemetry frames it missed, the device's status. The device enforces the safety limits
itself, every sample. When the job has run, the host replays the step on the streamed
signals (:mod:`fatigue_bench.link.replay`) for the record, and checks that the device's
commands are the step's.
"""

from __future__ import annotations

import time

import numpy as np

from ..campaign.backend import BenchUnavailable, HoldRefused
from ..control.controller import Controller
from ..control.record import REC
from ..drive.limits import limit_values
from . import protocol as P
from . import rt_layout as L
from .host import (
    ACK_FRAMES,
    ARM_FRAMES,
    CONNECT_TIMEOUT_S,
    HOLDING,
    LinkedBench,
    LinkLost,
    SafetyStop,
    stop_text,
)
from .job import INCOMPLETE, READY, Job
from .replay import replay
from .supervisor import Supervisor

T = P.TELEMETRY_SAMPLES
BETWEEN = "between cycles: "
HOLD = None  # the rows of a hold: every sample on the last row of the last job
#: device status bits that stop a job (the device stops it itself)
JOB_STOPS = P.ST_ESTOP | P.ST_WATCHDOG | P.ST_FAULT | P.ST_SUPPLY_LOW | P.ST_LIMIT


class DeviceExecutedBench(LinkedBench):
    """A bench at ``host:port`` whose device runs the controller step."""

    mode = P.MODE_DEVICE

    def connect(self, controller: Controller) -> None:
        self._controller = controller
        self.cfg = np.zeros(L.CFG.size)
        c = L.LC
        self.cfg[c.position_min : c.max_following + 1] = limit_values(self.profile.safety)
        self.cfg[c.period_ns] = controller.reference.dt * 1e9
        self.box = np.zeros(L.BOX.size)
        self.st = controller.st.copy()
        self.rest = controller.refs[0].copy()
        self._first = True
        Supervisor.warm(self.key.size)  # before the device waits for its host
        try:
            self.sock.connect(self.peer)
            self.session = self._handshake()
        except OSError as exc:
            raise BenchUnavailable(self._unavailable(f"({exc.strerror or exc})")) from None
        self.sup = Supervisor(self.sock, self.link, self.session, self.timeout_s)
        self.sup.start()
        self._thread = self.sup  # the session is served from now on
        self.session_notes = {"executes": "device", "keyed": bool(self.key.size),
                              "scheduling": self.sup.scheduling}  # fmt: skip

    # --- a job -----------------------------------------------------------------------
    def _send_job(self, rows: np.ndarray) -> int:
        """Send ``rows`` as the next job until the device says it is ready; its id."""
        ctl = self._controller
        self._job += 1
        job = Job(limit_values(self.profile.safety), ctl.c, ctl.p_nom, self.st, rows, self._first)
        frames, commit = job.frames(self.link, self.session, self._job), job.commit()
        commit_frame = self.link.pack(P.JOB_COMMIT, self.session, self._job, *commit)
        deadline, first = time.monotonic() + CONNECT_TIMEOUT_S, 0
        while time.monotonic() < deadline:
            self.sup.send_paced(frames[first // P.JOB_WORDS :])
            answer = self.sup.wait_ready(self._job, commit_frame, 0.2)
            if answer is None or answer[0] == INCOMPLETE:
                first = answer[1] if answer else 0
                continue
            if answer[0] != READY:
                raise SafetyStop(f"the device refused the job ({_refusal(answer[1])})")
            self._first = False
            return self._job
        raise LinkLost(f"the device did not take the job within {CONNECT_TIMEOUT_S:g} s")

    def _run_job(self, rows: np.ndarray, what: str, record: np.ndarray | None = None) -> int:
        """Run ``rows`` on the device; the record (the host's replay) into ``record``.

        The samples come in order: first those before the job (idle, or holding on the
        last job's row), then the job's rows, then its hold (left for the next job)."""
        self._raise_if_lost(BETWEEN)
        n = len(rows)
        job_id = self._send_job(rows)
        rec = record if record is not None else np.zeros((n, REC.size))
        self._times = np.zeros(n, np.int64)
        self._late0, self._ignored0 = self.sup.late, self.sup.ignored
        self.sup.run(job_id)
        started, since, done = False, time.monotonic(), 0
        while done < n:
            s = self.sup.take()
            if s is None:
                self._raise_if_lost(what, done)
                if not started and time.monotonic() - since > ARM_FRAMES * self._dt + 0.1:
                    self._stop(what, 0, L.STOP_NOT_ARMED, float(self.sup.status))
                time.sleep(0.005)
                continue
            if not started:
                begin = np.flatnonzero(s["job"] == job_id)
                cut = begin[0] if begin.size else s.size
                self._check(s[:cut], HOLD, self.rest[None, :], None, what, 0)
                if not begin.size:
                    continue
                started, s = True, s[cut:]
            end = np.flatnonzero((s["job"] != job_id) | (s["row"] < 0))
            if end.size:
                self.sup.push_back(s[end[0] :])
                s = s[: end[0]]
            done = self._check(s, s["row"].astype(np.int64), rows, rec, what, done)
            if end.size and done < n:  # the device stopped running the job
                self._stop(what, done, L.STOP_DEVICE, float(self.sup.status))
        self.rest[:] = rows[-1]
        self.st_end = self.st.copy()
        return n

    def _check(self, s, row, rows, rec, what: str, done: int) -> int:
        """Replay the samples ``s`` (``row`` -1: holding on ``self.rest``) and stop on what
        they show; the job's rows done after them."""
        keep = s["job"] != 0  # idle: the device ran no step
        row = np.full(s.size, -1, np.int64) if row is HOLD else row
        s, row = s[keep], row[keep]
        if not s.size:
            return done
        meas = np.stack([s["y"], s["p_p"], s["p_n"], s["load"]], axis=1)
        rec = rec if rec is not None else np.zeros((1, REC.size))
        ctl = self._controller
        i, code, value = replay(meas, s["u"].copy(), row, rows, self.rest, self.st, ctl.c,
                                ctl.p_nom, self.cfg[L.LC.position_min :], rec)  # fmt: skip
        ran = row[:i] >= 0
        self._times[row[:i][ran]] = s["t_us"][:i][ran]
        done = int(row[i - 1]) + 1 if i and row[i - 1] >= 0 else done
        stops = np.flatnonzero(s["status"] & JOB_STOPS)
        j = int(stops[0]) if stops.size else s.size  # where the device went to its safe state
        at = int(row[min(i, j)]) if min(i, j) < s.size and row[min(i, j)] >= 0 else done
        if code > 0 and i <= j:  # the device found it too (j == i), or missed it
            self._stop(what, at, code, value, local=j == i)
        if j < s.size and j <= i:
            self._stop(what, at, L.STOP_DEVICE, float(s["status"][j]), local=True)
        if code < 0:
            raise SafetyStop(f"{what}sample {at}: the device applied {s['u'][i]:.6f} V, the "
                             f"controller step gives {value:.6f} V: the device does not run "
                             "the shared step", samples=at)  # fmt: skip
        return done

    def _stop(self, what: str, k: int, code: int, value: float, local: bool = False) -> None:
        """Send the device to its safe state (acknowledged, or said until it gives up),
        then raise why. ``local``: the device went to its safe state by itself, in the
        very sample (the stop said then only latches it)."""
        box = self.box
        box[L.LB.stop], box[L.LB.stop_k], box[L.LB.stop_value] = code, k, value
        box[L.LB.stop_status] = value if code in (L.STOP_DEVICE, L.STOP_NOT_ARMED) else 0
        ack = self.sup.emergency_stop(ACK_FRAMES * self._dt)
        box[L.LB.stop_ack] = 0.0 if local else ack
        kind = LinkLost if code == L.STOP_LINK_LOST else SafetyStop
        at = "" if what in (BETWEEN, HOLDING) else f"sample {k}: "
        why = stop_text(box, self.profile.safety, self._where(), heard="telemetry")
        raise kind(f"{what}{at}{why}",
                   samples=k if at else 0)  # fmt: skip

    def _raise_if_lost(self, what: str, k: int = 0) -> None:
        if self.sup.lost_for_ms:
            why = self.sup.lost_why()
            if why:
                self.sup.emergency_stop(ACK_FRAMES * self._dt)
                raise LinkLost(f"{what}{why}", samples=k)
            self._stop(what, k, L.STOP_LINK_LOST, self.sup.lost_for_ms)

    def hold(self, controller: Controller, mode: str, released) -> dict:
        """``fatigue-bench pause``, under control: the device holds on the last row of
        the last job, as between any two cycles; the host goes on supervising it, and
        replays and checks every sample of the hold as it comes. A device-executed
        session holds no other way: a safe-state hold is refused (the run goes on)."""
        if mode == "safe-state":
            raise HoldRefused("a device-executed session holds under control only")
        while not released():
            self._raise_if_lost(HOLDING)
            s = self.sup.take()
            if s is None:
                time.sleep(0.02)
                continue
            ahead = np.flatnonzero(s["job"] > self._job)
            if ahead.size:  # (none: the next job is not sent before the hold ends)
                self.sup.push_back(s[ahead[0] :])
                s = s[: ahead[0]]
            self._check(s, HOLD, self.rest[None, :], None, HOLDING, 0)
        return {}

    @property
    def _dt(self) -> float:
        return self.cfg[L.LC.period_ns] / 1e9

    # --- the contract ----------------------------------------------------------------
    def _first_position(self) -> float:
        y0 = self.sup.first_position(CONNECT_TIMEOUT_S)
        if y0 is None:
            self._raise_if_lost("homing to the start position: ")
            raise LinkLost(f"no telemetry from {self._where()} within {CONNECT_TIMEOUT_S:g} s")
        return y0

    def run_cycle(self, cycle: int, controller: Controller, record: np.ndarray) -> dict:
        n = self._run_job(controller.refs, f"at cycle {cycle}, ", record)
        controller.st[:] = self.st_end
        period = np.diff(self._times[:n]) % 2**32  # the device's own sampling
        jitter = np.abs(period * 1e3 - self.cfg[L.LC.period_ns]) / 1e3
        jitter = jitter if jitter.size else np.full(1, np.nan)
        counts = self.sup.take_counts()
        return {
            "jitter_p50_us": float(np.percentile(jitter, 50)),
            "jitter_p99_us": float(np.percentile(jitter, 99)),
            "jitter_max_us": float(jitter.max()),
            "lost_frames": float(counts["lost"]),
            "late_commands": float(self.sup.late - self._late0),
            "foreign_frames": float(counts["foreign"]),
            "duplicate_frames": float(counts["duplicates"]),
            "reordered_frames": float(counts["reordered"]),
            "ignored_by_device": float(self.sup.ignored - self._ignored0),
        }

    def close(self) -> None:
        if self.sock.fileno() < 0:
            return
        if self._thread is not None:
            self.sup.emergency_stop(ACK_FRAMES * self._dt)
            self.sup.quit()
            self._thread = None
        super().close()


REFUSALS = {
    1: "its sizes do not add up",
    2: "its CRC does not hold",
    3: "the device runs another version of the controller step",
    4: "it has no controller state to go on with",
}


def _refusal(detail: int) -> str:
    return REFUSALS.get(detail, f"code {detail}")
