"""The device's controller in a device-executed session: it runs the jobs its host sent.

Every period, :meth:`Executor.step` runs the shared controller step (the one the host
and the simulation run) on the sensed signals and the job's next reference row, then the
job's safety limits on the same signals; after the last row it holds that row under
control until the next job starts. :class:`Telemetry` keeps what the device did, sample
by sample, for the TELEMETRY frames and for resending the ones the host missed.
"""

from __future__ import annotations

import numpy as np

from ..control.layout import R, S
from ..control.step import controller_step
from ..drive.limits import breach
from ..link import protocol as P
from ..link.job import (
    HISTORY,
    INCOMPLETE,
    LIMITS,
    NO_STATE,
    READY,
    REFUSED,
    SAMPLE,
    Job,
    JobAssembly,
    pack_telemetry,
)


class Executor:
    def __init__(self) -> None:
        self.assembly: JobAssembly | None = None
        self.pending: tuple[int, Job] | None = None  # committed, not started
        self.job: Job | None = None
        self.job_id = 0
        self.next_row = -1  # the row to run next; -1: holding on the last one
        self.st: np.ndarray | None = None
        self.lim = np.zeros(len(LIMITS))
        self.meas = np.zeros(4)

    @property
    def running(self) -> bool:
        """Whether a job's rows are being run (not yet holding)."""
        return self.job is not None and self.next_row >= 0

    def data(self, job_id: int, payload: tuple) -> bool:
        """Take a JOB_DATA chunk; whether it was fresh (job ids only grow: a chunk of a job
        already started, or older than the one being assembled, is a replay)."""
        if job_id <= self.job_id or (self.assembly and job_id < self.assembly.job_id):
            return False
        if self.assembly is None or self.assembly.job_id != job_id:
            self.assembly = JobAssembly(job_id)
        offset, count, _ = payload[:3]
        self.assembly.add(offset, count, np.asarray(payload[3:]))
        return True

    def has(self, job_id: int, offset: int, count: int) -> bool:
        """Whether a chunk would add nothing: of a job already started (or older), or
        words of the job being assembled that it already has."""
        if job_id <= self.job_id:
            return True
        a = self.assembly
        if a is None or a.job_id != job_id or count > P.JOB_WORDS:
            return False
        return offset + count <= a.have.size and bool(a.have[offset : offset + count].all())

    def commit(self, job_id: int, payload: tuple) -> tuple[int, int] | None:
        """The JOB_READY payload that answers a commit of ``job_id`` (None: a stale commit,
        of a job older than the one that runs, not answered)."""
        if job_id == self.job_id and self.job is not None:
            return READY, 0  # said again: it runs already
        if job_id <= self.job_id:
            return None
        if self.assembly is None or self.assembly.job_id != job_id:
            return INCOMPLETE, 0
        state, detail, job = self.assembly.check(payload)
        if job is not None:
            if not job.take_state and self.st is None:
                return REFUSED, NO_STATE  # no state to go on with
            self.pending = (job_id, job)
        return state, detail

    def start(self, job_id: int) -> None:
        """Start ``job_id`` if it is committed and no other job's rows are running."""
        if self.pending is None or self.pending[0] != job_id or self.running:
            return
        _, job = self.pending
        self.pending, self.assembly = None, None
        if job.take_state or self.st is None:
            self.st = job.st.copy()
        self.job, self.job_id, self.next_row = job, job_id, 0
        self.lim = job.limits

    def halt(self) -> None:
        """The safe state: no more steps (the state is kept as it was)."""
        self.job, self.next_row = None, -1

    def step(self, meas: np.ndarray) -> tuple[float, int, int]:
        """One period: ``(u, row, breach code)``; ``row`` is the job's row run (-1: the
        hold). A breach code other than 0 means the command must not be applied."""
        job = self.job
        row = self.next_row
        ref = job.rows[row] if row >= 0 else job.rows[-1]
        self.meas[:] = meas
        u = controller_step(self.st, self.meas, ref, job.c, job.p_nom)
        code, _ = breach(self.lim, self.meas, ref[R.y_d], self.st[S.mode] < 0.5)
        if row >= 0:
            self.next_row = row + 1 if row + 1 < len(job.rows) else -1
        return u, row, code


class Telemetry:
    """What the device did, sample by sample: the frames to send, and to send again."""

    def __init__(self) -> None:
        self.ring = np.zeros(HISTORY, SAMPLE)
        self.k = 0  # samples so far in this session

    def add(self, status: int, job: int, row: int, t_us: int, meas, u: float) -> bool:
        """Keep one sample; whether a frame's worth is complete."""
        s = self.ring[self.k % HISTORY]
        s["status"], s["job"], s["row"], s["t_us"] = status, job, row, t_us & 0xFFFFFFFF
        s["y"], s["p_p"], s["p_n"], s["load"], s["u"] = meas[0], meas[1], meas[2], meas[3], u
        self.k += 1
        return self.k % P.TELEMETRY_SAMPLES == 0

    def frame(self, link: P.Link, session: int, k0: int, late: int, ignored: int) -> bytes | None:
        """The TELEMETRY frame that starts at sample ``k0`` (None once it is forgotten)."""
        if k0 % P.TELEMETRY_SAMPLES or k0 + P.TELEMETRY_SAMPLES > self.k or k0 < self.k - HISTORY:
            return None
        at = np.arange(k0, k0 + P.TELEMETRY_SAMPLES) % HISTORY
        return pack_telemetry(link, session, k0, late, ignored, self.ring[at])
