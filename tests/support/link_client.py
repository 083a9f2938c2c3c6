"""A bare client of the hardware link, for probing a device as a host or an intruder would."""

from __future__ import annotations

import socket
import time

from fatigue_bench.emulator.device import LATCHED
from fatigue_bench.link import protocol as P


class RawClient:
    """A UDP socket that speaks the link's frames to ``port`` on loopback."""

    def __init__(self, port: int, key: bytes | None = None, timeout: float = 5.0):
        self.shared = P.Link(key)  # the handshake's
        self.link = self.shared  # the session's, once one is open
        self.welcome: P.Frame | None = None
        self.busy = False
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.settimeout(timeout)
        self.sock.connect(("127.0.0.1", port))
        self.session = 0

    def hello(self, period_us: int = 1000, tries: int = 100, mode: int = P.MODE_HOST) -> int:
        """Open a session (HELLO, CHALLENGE, HELLO with its cookie, WELCOME); its id (0
        when the device did not welcome this client: ``busy`` says whether it said it
        serves another host). The session's frames are sealed with its own key."""
        nonce, cookie = P.new_nonce(), 0
        self.busy = False
        self.sock.settimeout(0.05)
        try:
            for _ in range(tries):
                self.sock.send(self.shared.pack(P.HELLO, 0, 0, period_us, mode, 0, nonce, cookie))
                try:
                    while True:
                        f = self.shared.unpack(self.sock.recv(512))
                        if f.kind == P.CHALLENGE and f.payload[3] == nonce:
                            self.busy = bool(f.payload[0] & P.CH_BUSY)
                            if f.payload[4] and f.payload[4] != cookie:
                                cookie = f.payload[4]  # answered at once, in this try
                                self.sock.send(self.shared.pack(P.HELLO, 0, 0, period_us, mode,
                                                                0, nonce, cookie))  # fmt: skip
                        if f.kind == P.WELCOME and f.payload[3:] == (nonce, cookie):
                            self.session = f.session
                            self.link = self.shared.for_session(nonce, cookie, f.session)
                            self.welcome = f
                            return f.session
                except (TimeoutError, P.FrameError):
                    continue
            return 0
        finally:
            self.sock.settimeout(5.0)

    def _received(self) -> P.Sensor | None:
        """One datagram: a sensor frame of this client's session, or None (anything else)."""
        try:
            f = self.link.unpack(self.sock.recv(512))
        except P.FrameError:
            return None
        return P.as_sensor(f) if f.kind == P.SENSOR and f.session == self.session else None

    def sensor(self) -> P.Sensor:
        """The next sensor frame of this client's session."""
        while (s := self._received()) is None:
            pass
        return s

    def latest_sensor(self) -> P.Sensor:
        """The newest sensor frame of this session: the next one, and any queued behind it
        (a client that lags on a loaded machine answers the present, not the past)."""
        s, timeout = self.sensor(), self.sock.gettimeout()
        self.sock.setblocking(False)
        try:
            while True:
                s = self._received() or s
        except BlockingIOError:
            return s
        finally:
            self.sock.settimeout(timeout)

    def _answer_enabling(self, s: P.Sensor, u: float) -> None:
        """Answer ``s`` with an enabling command of ``u``, or with a disable if the device
        latched its safe state (as a lagging client on a loaded machine may make it)."""
        self.command(s.seq, 0 if s.status & LATCHED else P.FL_ENABLE, u)

    def drive(self, u: float) -> P.Sensor:
        """Answer the newest frame with an enabling command of ``u``: the frame answered."""
        s = self.latest_sensor()
        self._answer_enabling(s, u)
        return s

    def enable(self, u: float = 0.0, tries: int = 5000) -> P.Sensor:
        """Drive until the device says it is enabled; that frame (not answered)."""
        for _ in range(tries):
            s = self.latest_sensor()
            if s.status & P.ST_ENABLED:
                return s
            self._answer_enabling(s, u)
        raise AssertionError("the device never enabled")

    def command(self, seq: int, flags: int, u: float, session: int | None = None) -> None:
        s = self.session if session is None else session
        self.sock.send(self.link.command(s, P.Command(seq, flags, u)))

    def answer(self, flags: int, u: float, frames: int) -> list[P.Sensor]:
        """Answer ``frames`` sensor frames with the same command; the frames."""
        out = []
        for _ in range(frames):
            s = self.sensor()
            out.append(s)
            self.command(s.seq, flags, u)
        return out

    def wait_for_a_host(self, stop) -> None:
        """Until another host holds the device's session (the device answers "busy"), or
        ``stop`` is set: an unkeyed device serves whoever says HELLO first, so an intruder
        that means to be refused waits until the device refuses it."""
        while not stop.is_set():
            if self.hello(tries=1):
                self.bye()
                time.sleep(0.01)
            elif self.busy:
                return

    def say_hello_and_leave(self, nonce: int, mode: int = P.MODE_HOST) -> None:
        """An intruder's HELLO (on a non-blocking socket), with a guessed cookie; should
        the device be free after all (the host not there yet) and welcome it through
        the challenge, it leaves at once."""
        self.sock.send(self.shared.pack(P.HELLO, 0, 0, 1000, mode, 0, nonce, nonce ^ 0x5A5A))
        while True:
            try:
                f = self.shared.unpack(self.sock.recv(2048))
            except (BlockingIOError, P.FrameError):
                return
            if f.kind == P.CHALLENGE and f.payload[4]:
                self.sock.send(self.shared.pack(P.HELLO, 0, 0, 1000, mode, 0, f.payload[3],
                                                f.payload[4]))  # fmt: skip
            elif f.kind == P.WELCOME:
                link = self.shared.for_session(f.payload[3], f.payload[4], f.session)
                self.sock.send(link.pack(P.BYE, f.session, 0))

    def bye(self) -> None:
        self.sock.send(self.link.pack(P.BYE, self.session, 0))

    def close(self) -> None:
        self.sock.close()
