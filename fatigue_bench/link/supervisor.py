"""The host's supervision of a device-executed session, in its own thread.

It reads every datagram of the session: TELEMETRY frames (kept until the run takes them,
in order), JOB_READY answers. Every :data:`BEAT_S` it sends the heartbeat (the job to
run, or a disable when there is none, or the emergency stop once one is asked) and asks
again for the telemetry frames that have not come (RESEND). It notices when the device
falls silent for longer than the link timeout.
"""

from __future__ import annotations

import socket
import threading
import time

import numpy as np

from . import protocol as P
from .executor import HISTORY
from .job import unpack_telemetry

T = P.TELEMETRY_SAMPLES
#: how often the heartbeat goes out (the device's heartbeat timeout is 10 times longer)
BEAT_S = 0.01
#: a missing telemetry frame is asked for again after this long
ASK_AGAIN_S = 0.03
#: JOB_DATA frames sent at once (about 40 kB)
BURST = 32


class Supervisor:
    def __init__(self, sock: socket.socket, link: P.Link, session: int, timeout_s: float):
        self.sock, self.link, self.session, self.timeout_s = sock, link, session, timeout_s
        sock.settimeout(0.002)
        self.frames: dict[int, np.ndarray] = {}  # first sample -> samples, not yet taken
        self.cursor = 0  # the next sample the run takes
        self.top = 0  # one past the newest sample received
        self.asked: dict[int, float] = {}
        self.ready: dict[int, tuple] = {}
        self.run_id = 0
        self.stopping = False
        self.stop_from = 0  # the newest sample known when the stop was sent
        self.ack_k = -1  # the first sample in the safe state after it, with the stop bit
        self.late = self.ignored = self.status = 0
        self.counts = dict(lost=0, foreign=0, duplicates=0, reordered=0)
        self.last_rx = time.monotonic()
        self.lost_for_ms = 0.0
        self.y0: float | None = None
        self._pushed: np.ndarray | None = None
        self._lock = threading.Lock()
        self._quit = False

    # --- the thread --------------------------------------------------------------------
    def serve(self) -> None:
        next_beat = 0.0
        while not self._quit:
            try:
                data = self.sock.recv(2048)
            except (TimeoutError, BlockingIOError, ConnectionRefusedError):
                data = None
            now = time.monotonic()
            if data:
                self._take_in(data, now)
            if now >= next_beat:
                self._beat()
                self._ask_missing(now)
                next_beat = now + BEAT_S
            if not self.lost_for_ms and now - self.last_rx > self.timeout_s:
                self.lost_for_ms = (now - self.last_rx) * 1e3

    def _take_in(self, data: bytes, now: float) -> None:
        try:
            f = self.link.unpack(data)
        except P.FrameError:
            self.counts["foreign"] += 1
            return
        if f.session != self.session:
            self.counts["foreign"] += 1
        elif f.kind == P.TELEMETRY:
            self._telemetry(f, data, now)
        elif f.kind == P.JOB_READY:
            self.ready[f.seq] = f.payload
            self.last_rx = now
        else:
            self.counts["foreign"] += 1

    def _telemetry(self, f: P.Frame, data: bytes, now: float) -> None:
        k0 = f.seq
        if k0 % T or k0 > self.top + HISTORY:
            self.counts["foreign"] += 1
            return
        with self._lock:
            if k0 < self.cursor or k0 in self.frames:
                self.counts["duplicates"] += 1
                return
            if k0 < self.top:
                self.counts["reordered"] += 1  # it fills a gap (resent, or overtaken)
            s = unpack_telemetry(f, data)
            self.frames[k0] = s
        self.top = max(self.top, k0 + T)
        self.late, self.ignored = f.payload[1], f.payload[2]
        self.status = int(s["status"][-1])
        self.last_rx = now
        if self.y0 is None:
            self.y0 = float(s["y"][0])
        if self.stopping and self.ack_k < 0:
            safe = (s["status"] & P.ST_ESTOP) & ~(s["status"] & P.ST_ENABLED)
            if safe.any():
                self.ack_k = k0 + int(np.argmax(safe != 0))

    def _beat(self) -> None:
        if self.stopping:
            flags, seq = P.FL_ESTOP, 0
        elif self.run_id:
            flags, seq = P.FL_ENABLE | P.FL_RUN, self.run_id
        else:
            flags, seq = 0, 0  # a disable: the safe state, latches reset
        self.send(self.link.command(self.session, P.Command(seq, flags, 0.0)))

    def _ask_missing(self, now: float) -> None:
        with self._lock:
            gaps = [k for k in range(self.cursor, self.top - T, T) if k not in self.frames]
        if gaps and gaps[0] < self.top - HISTORY:
            self.counts["lost"] += 1  # forgotten by the device: the run cannot go on
            self.lost_for_ms = self.lost_for_ms or (now - self.last_rx) * 1e3 or 1.0
            return
        for k in gaps[:50]:
            if now - self.asked.get(k, 0.0) > ASK_AGAIN_S:
                self.send(self.link.pack(P.RESEND, self.session, k, 1))
                self.asked[k] = now

    # --- what the run asks ---------------------------------------------------------------
    def send(self, frame: bytes) -> None:
        try:
            self.sock.send(frame)
        except OSError:
            pass  # the device is gone: the link timeout says so

    def send_paced(self, frames: list[bytes]) -> None:
        """Send ``frames`` in bursts of :data:`BURST`, a period apart: a device takes
        its datagrams once a period, and its socket's buffer holds a few hundred kB."""
        for at in range(0, len(frames), BURST):
            for f in frames[at : at + BURST]:
                self.send(f)
            time.sleep(1e-3)

    def take(self) -> np.ndarray | None:
        """The samples received in order since the last take (None: none yet)."""
        out = [] if self._pushed is None else [self._pushed]
        self._pushed = None
        with self._lock:
            while self.cursor in self.frames:
                out.append(self.frames.pop(self.cursor))
                self.asked.pop(self.cursor, None)
                self.cursor += T
        return np.concatenate(out) if out else None

    def push_back(self, samples: np.ndarray) -> None:
        """Samples taken but not used: the next take starts with them."""
        self._pushed = samples if samples.size else None

    def first_position(self, timeout_s: float) -> float | None:
        deadline = time.monotonic() + timeout_s
        while self.y0 is None and time.monotonic() < deadline and not self.lost_for_ms:
            time.sleep(0.005)
        return self.y0

    def run(self, job_id: int) -> None:
        self.run_id = job_id
        self._beat()

    def wait_ready(self, job_id: int, commit: bytes, timeout_s: float) -> tuple | None:
        """Commit ``job_id`` (said again every 50 ms); the device's answer, or None."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.send(commit)
            until = min(deadline, time.monotonic() + 0.05)
            while time.monotonic() < until:
                if job_id in self.ready:
                    return self.ready.pop(job_id)
                time.sleep(0.001)
        return None

    def emergency_stop(self, timeout_s: float) -> float:
        """Say the emergency stop until the device's telemetry shows it in its safe state;
        the periods from the newest sample known when it was said to that one (an upper
        bound: the telemetry comes in frames), or -1."""
        if not self.stopping:
            self.stop_from, self.stopping = self.top, True
        self._beat()
        deadline = time.monotonic() + timeout_s + 2 * T * 1e-3
        while self.ack_k < 0 and time.monotonic() < deadline and not self.lost_for_ms:
            time.sleep(0.002)
        return float(max(self.ack_k - self.stop_from, 0)) if self.ack_k >= 0 else -1.0

    def take_counts(self) -> dict:
        out, self.counts = self.counts, dict(lost=0, foreign=0, duplicates=0, reordered=0)
        return out

    def quit(self) -> None:
        self._quit = True
