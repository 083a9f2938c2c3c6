"""A bare host of the link for probing a device: one UDP socket (one address), the
handshake, and the frames of its session, with deadlines that a loaded machine holds.

It is the wire alone: nothing of the campaign's host loop, so that what a probe sees is
what the device did.
"""

from __future__ import annotations

import select
import socket
import time
from dataclasses import dataclass

import numpy as np

from ..link import protocol as P
from ..link.job import Job, unpack_telemetry

#: how long a probe waits for an answer at most (s): generous for a loaded machine
WAIT_S = 1.0
#: the status bits that hold the safe state until a disable (docs/hardware-link.md)
LATCHED = P.ST_ESTOP | P.ST_WATCHDOG | P.ST_FAULT | P.ST_BAD_COMMAND | P.ST_LIMIT


@dataclass
class Target:
    """The device under test and what it was configured with."""

    host: str
    port: int
    key: bytes | None
    period_us: int = 1000
    u_max: float = 10.0
    watchdog_periods: int = 20
    heartbeat_periods: int = 100


class Client:
    def __init__(self, target: Target):
        self.t = target
        self.shared = P.Link(target.key)
        self.link = self.shared
        self.session, self.nonce, self.cookie = 0, 0, 0
        self.welcome: P.Frame | None = None
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.connect((target.host, target.port))
        self.sock.setblocking(False)
        self.beat = 0  # the heartbeat's counter

    # --- the wire ------------------------------------------------------------------
    def send(self, data: bytes) -> None:
        try:
            self.sock.send(data)
        except OSError:  # nothing listens (yet): the datagram is lost, as on a wire
            pass

    def raw(self, timeout: float = WAIT_S) -> bytes | None:
        """The next datagram, or None after ``timeout``."""
        end = time.monotonic() + timeout
        while True:
            try:
                return self.sock.recv(4096)
            except (BlockingIOError, ConnectionRefusedError):
                left = end - time.monotonic()
                if left <= 0:
                    return None
                select.select([self.sock], [], [], left)

    def frame(
        self, kinds: tuple[int, ...], timeout: float = WAIT_S
    ) -> tuple[P.Frame, bytes] | None:
        """The next frame of one of ``kinds`` (the session's, or the handshake's)."""
        end = time.monotonic() + timeout
        while True:  # at least one look, even with no time to wait
            data = self.raw(max(0.0, end - time.monotonic()))
            if data is None:
                return None
            for link in (self.link, self.shared):
                try:
                    f = link.unpack(data)
                except P.FrameError:
                    continue
                if f.kind in kinds:
                    return f, data
                break

    def drain(self) -> None:
        while self.raw(0.0) is not None:
            pass

    # --- the handshake -----------------------------------------------------------------
    def hello_frame(self, nonce: int, cookie: int, mode: int = P.MODE_HOST) -> bytes:
        return self.shared.pack(P.HELLO, 0, 0, self.t.period_us, mode, 0, nonce, cookie)

    def ask(self, nonce: int, cookie: int = 0, mode: int = P.MODE_HOST,
            timeout: float = WAIT_S) -> P.Frame | None:  # fmt: skip
        """Say HELLO (again every 50 ms); the CHALLENGE or WELCOME that answers ``nonce``."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.send(self.hello_frame(nonce, cookie, mode))
            got = self.frame((P.CHALLENGE, P.WELCOME), 0.05)
            while got is not None:
                f = got[0]
                if f.payload[3] == nonce:
                    return f
                got = self.frame((P.CHALLENGE, P.WELCOME), 0.0)
        return None

    def open(self, mode: int = P.MODE_HOST) -> bool:
        """Open a session through the challenge; whether the device welcomed us."""
        nonce = P.new_nonce()
        f = self.ask(nonce, 0, mode)
        if f is None or f.kind != P.CHALLENGE or not f.payload[4]:
            return False
        w = self.ask(nonce, f.payload[4], mode)
        if w is None or w.kind != P.WELCOME:
            return False
        self.nonce, self.cookie, self.session, self.welcome = nonce, f.payload[4], w.session, w
        self.link = self.shared.for_session(nonce, self.cookie, w.session)
        self.beat = 0
        return True

    def bye(self) -> None:
        if self.session:
            self.send(self.link.pack(P.BYE, self.session, 0))

    def close(self) -> None:
        self.bye()
        self.sock.close()

    # --- host-executed -------------------------------------------------------------------
    def sensor(self, timeout: float = WAIT_S) -> P.Sensor | None:
        got = self.frame((P.SENSOR,), timeout)
        return P.as_sensor(got[0]) if got else None

    def latest(self, timeout: float = WAIT_S) -> P.Sensor | None:
        """The newest sensor frame (the next one, and any queued behind it)."""
        s = self.sensor(timeout)
        while s is not None and (n := self.sensor(0.0)) is not None:
            s = n
        return s

    def command(self, seq: int, flags: int, u: float, session: int | None = None) -> bytes:
        """Send the command frame of ``seq``; its bytes (to replay)."""
        data = self.sealed(seq, flags, u, session)
        self.send(data)
        return data

    def sealed(self, seq: int, flags: int, u: float, session: int | None = None) -> bytes:
        """The bytes of a command frame of this session (or ``session``), not sent."""
        return self.link.command(self.session if session is None else session,
                                 P.Command(seq, flags, u))  # fmt: skip

    def answer(self, flags: int, u: float, frames: int) -> list[P.Sensor]:
        """Answer ``frames`` sensor frames (the newest each time) with the same command."""
        out = []
        for _ in range(frames):
            s = self.latest()
            if s is None:
                break
            out.append(s)
            self.command(s.seq, flags, u)
        return out

    def enable(self, u: float = 0.0, tries: int = 2000) -> P.Sensor | None:
        """Answer until the device reports itself enabled (a disable first where it latched
        its safe state); that frame, or None."""
        for _ in range(tries):
            s = self.latest()
            if s is None:
                return None
            if s.status & P.ST_ENABLED:
                return s
            self.command(s.seq, 0 if s.status & LATCHED else P.FL_ENABLE, u)
        return None

    # --- device-executed -------------------------------------------------------------------
    def telemetry(self, timeout: float = WAIT_S) -> tuple[P.Frame, np.ndarray] | None:
        got = self.frame((P.TELEMETRY,), timeout)
        return (got[0], unpack_telemetry(*got)) if got else None

    def newest_sample(self, timeout: float = WAIT_S) -> tuple[P.Frame, np.ndarray] | None:
        """The newest TELEMETRY frame (the next one and any behind it)."""
        t = self.telemetry(timeout)
        while t is not None and (n := self.telemetry(0.0)) is not None:
            t = n
        return t

    def heartbeat(self, flags: int, job: int, seen: int, counter: int | None = None) -> bytes:
        if counter is None:
            self.beat += 1
            counter = self.beat
        data = self.link.pack(P.HEARTBEAT, self.session, counter, flags, job, seen, 0)
        self.send(data)
        return data

    def run(self, job_id: int, seconds: float, beats: bool = True) -> list[tuple[int, np.ndarray]]:
        """Run heartbeats for ``job_id`` every 10 ms for ``seconds`` (``beats`` False: none),
        each naming the newest sample seen, after a disable; the telemetry that came,
        ``(first sample, samples)`` a frame."""
        seen = self.seen() if beats else 0
        if beats:  # a disable first: it resets the latches (the watchdog of an idle session)
            self.heartbeat(0, 0, seen)
        frames, end, next_beat = [], time.monotonic() + seconds, 0.0
        while (now := time.monotonic()) < end:
            if beats and now >= next_beat:
                self.heartbeat(P.FL_ENABLE | P.FL_RUN, job_id, seen)
                next_beat = now + 0.01
            t = self.telemetry(0.002)
            if t is not None:
                frames.append((t[0].seq, t[1]))
                seen = max(seen, t[0].seq + P.TELEMETRY_SAMPLES)
        return frames

    def seen(self) -> int:
        """One past the newest telemetry sample (waiting for one)."""
        t = self.newest_sample()
        return t[0].seq + P.TELEMETRY_SAMPLES if t else 0

    def upload(self, job: Job, job_id: int, skip: tuple[int, ...] = (),
               commit: tuple | None = None) -> tuple[int, int] | None:  # fmt: skip
        """Send a job's chunks (but the ``skip`` ones) and its commit, and again from the
        first missing word while the device says it is incomplete (as a host does: a
        datagram lost on the way is not the device's fault); JOB_READY's (state, detail),
        or None when it did not answer."""
        frames = job.frames(self.link, self.session, job_id)
        first, answer = 0, None
        for _ in range(5):
            for i, f in enumerate(frames):
                if i not in skip and (i + 1) * P.JOB_WORDS > first:
                    self.send(f)
                    if i % 16 == 15:
                        time.sleep(0.002)  # a burst no longer than a socket's buffer
            self.send(self.link.pack(P.JOB_COMMIT, self.session, job_id,
                                     *(commit or job.commit())))  # fmt: skip
            got = self.frame((P.JOB_READY,), WAIT_S)
            answer = tuple(got[0].payload) if got else None
            if skip or answer is None or answer[0] != 1:  # INCOMPLETE: send again from there
                return answer
            first = answer[1]
        return answer
