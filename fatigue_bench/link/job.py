"""What a device-executed session sends ahead and streams back (docs/hardware-link.md).

In a device-executed session the device runs the shared controller step itself, every
period, from a **job** the host sent ahead: the safety limits, the controller's
constants, the nominal bench model, optionally its state, and the reference rows. A job
travels as :data:`~fatigue_bench.link.protocol.JOB_WORDS`-word chunks (JOB_DATA) and a
JOB_COMMIT that gives its sizes, a CRC-32 of its words and the layout of the step it was
built for; the device answers JOB_READY. What the device did comes back as TELEMETRY
frames of :data:`~fatigue_bench.link.protocol.TELEMETRY_SAMPLES` samples each: status,
job, row, time, the sensed signals and the command it applied.
"""

from __future__ import annotations

import functools
import zlib
from dataclasses import dataclass

import numpy as np

from ..control.layout import CONST, REF, STATE
from ..plant.params import MODEL_SIGNATURE, N_PARAMS
from . import protocol as P

#: the safety limits at the head of a job, in this order (the device checks them)
LIMITS = ("position_min", "position_max", "max_pressure", "max_load", "max_following")
#: JOB_COMMIT flags: take the controller's state from the job (else go on with its own)
TAKE_STATE = 1
#: JOB_READY states
READY, INCOMPLETE, REFUSED = 0, 1, 2
#: why a job is refused (JOB_READY's detail when REFUSED)
BAD_SIZES, BAD_CRC, BAD_LAYOUT, NO_STATE, NOT_FINITE = 1, 2, 3, 4, 5

#: samples the device keeps for resending (about a minute at 1 kHz)
HISTORY = 1 << 16

SAMPLE = np.dtype(
    [
        ("status", "<u4"),
        ("job", "<u4"),
        ("row", "<i4"),  # the job's row run; -1: holding on the job's last row
        ("t_us", "<u4"),  # device time of the sample, us (modulo 2**32)
        ("y", "<f8"),
        ("p_p", "<f8"),
        ("p_n", "<f8"),
        ("load", "<f8"),
        ("u", "<f8"),  # the command applied for the period
    ]
)
assert SAMPLE.itemsize == P.SAMPLE_SIZE


def layout_signature() -> str:
    """The layouts a job is made of, in its order: the limits, the controller's
    constants, the nominal bench model, the controller's state, a reference row."""
    limits = f"job_limits/{len(LIMITS)}:" + ",".join(LIMITS)
    return "|".join((limits, CONST.signature, MODEL_SIGNATURE, STATE.signature, REF.signature))


def step_layout_id() -> int:
    """A number for the layouts of a job and of the shared controller step (a device
    built for other layouts refuses the job)."""
    return zlib.crc32(layout_signature().encode())


#: the size of each part of a job, as the layouts declare it (the rows apart)
PART_SIZES = {"constants": CONST.size, "model": N_PARAMS, "state": STATE.size,
              "row": REF.size}  # fmt: skip
#: the most rows a job may carry
MAX_ROWS = (P.MAX_JOB_WORDS - len(LIMITS) - CONST.size - N_PARAMS - STATE.size) // REF.size


@dataclass
class Job:
    """A job's parts, as arrays (``limits`` in the order of :data:`LIMITS`)."""

    limits: np.ndarray
    c: np.ndarray
    p_nom: np.ndarray
    st: np.ndarray
    rows: np.ndarray
    take_state: bool

    @functools.cached_property
    def words(self) -> np.ndarray:
        """The job's words, in order (built once: the commit and the chunks both read them)."""
        return np.concatenate([self.limits, self.c, self.p_nom, self.st, self.rows.ravel()])

    def commit(self) -> tuple:
        """The JOB_COMMIT payload of this job."""
        w = self.words
        return (
            w.size,
            zlib.crc32(w.astype("<f8").tobytes()),
            len(self.rows),
            self.rows.shape[1],
            self.c.size,
            self.p_nom.size,
            self.st.size,
            step_layout_id(),
            TAKE_STATE if self.take_state else 0,
        )

    def frames(self, link: P.Link, session: int, job_id: int) -> list[bytes]:
        """The JOB_DATA frames of this job (the last one padded with zeros)."""
        w = self.words
        out = []
        for at in range(0, w.size, P.JOB_WORDS):
            chunk = np.zeros(P.JOB_WORDS)
            part = w[at : at + P.JOB_WORDS]
            chunk[: part.size] = part
            out.append(link.pack(P.JOB_DATA, session, job_id, at, part.size, 0, *chunk))
        return out


class JobAssembly:
    """The device's side: chunks of one job as they come, then its check at commit."""

    def __init__(self, job_id: int):
        self.job_id = job_id
        self.words = np.zeros(0)
        self.have = np.zeros(0, bool)

    def add(self, offset: int, count: int, words) -> None:
        if count > P.JOB_WORDS or offset > P.MAX_JOB_WORDS - count:
            return
        end = offset + count
        if end > self.words.size:
            grown = max(end, 2 * self.words.size)
            self.words = np.concatenate([self.words, np.zeros(grown - self.words.size)])
            self.have = np.concatenate([self.have, np.zeros(grown - self.have.size, bool)])
        self.words[offset:end] = words[:count]
        self.have[offset:end] = True

    def check(self, commit: tuple) -> tuple[int, int, Job | None]:
        """(state, detail, job): READY with the job; INCOMPLETE with the first word
        missing; REFUSED with why: BAD_LAYOUT (not this step's layouts, or a part whose
        size is not its layout's), BAD_SIZES (the words do not add up), BAD_CRC,
        NOT_FINITE (a word that is not a finite number)."""
        total, crc, n_rows, n_ref, n_c, n_p, n_st, layout, flags = commit
        sizes = {"constants": n_c, "model": n_p, "state": n_st, "row": n_ref}
        if layout != step_layout_id() or sizes != PART_SIZES or flags & ~TAKE_STATE:
            return REFUSED, BAD_LAYOUT, None
        if not 1 <= n_rows <= MAX_ROWS or len(LIMITS) + n_c + n_p + n_st + n_rows * n_ref != total:
            return REFUSED, BAD_SIZES, None
        have = np.concatenate([self.have, np.zeros(max(0, total - self.have.size), bool)])
        if not have[:total].all():
            return INCOMPLETE, int(np.argmin(have[:total])), None
        w = self.words[:total]
        if zlib.crc32(w.astype("<f8").tobytes()) != crc:
            return REFUSED, BAD_CRC, None
        if not np.isfinite(w).all():
            return REFUSED, NOT_FINITE, None
        cuts = np.cumsum([len(LIMITS), n_c, n_p, n_st])
        limits, c, p_nom, st, rows = (part.copy() for part in np.split(w, cuts))
        rows = rows.reshape(n_rows, n_ref)
        return READY, 0, Job(limits, c, p_nom, st, rows, bool(flags & TAKE_STATE))


def pack_telemetry(link: P.Link, session: int, k0: int, late: int, ignored: int,
                   samples: np.ndarray) -> bytes:  # fmt: skip
    """A TELEMETRY frame of the samples ``k0 ..`` (a full frame's worth, or fewer)."""
    body = np.zeros(P.TELEMETRY_SAMPLES, SAMPLE)
    body[: len(samples)] = samples
    head = P.telemetry_head(session, k0, len(samples), late, ignored)
    return link.seal(head + body.tobytes())


def unpack_telemetry(frame: P.Frame, data: bytes) -> np.ndarray:
    """The samples of a TELEMETRY frame (``frame`` is ``data`` unpacked)."""
    count = min(frame.payload[0], P.TELEMETRY_SAMPLES)
    start = P.HEADER_SIZE + P.TELEMETRY_HEAD
    return np.frombuffer(data, SAMPLE, count, start).copy()
