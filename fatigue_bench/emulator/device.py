"""The device's side of the link protocol, as plain logic: which host it obeys, and what.

:class:`DeviceSession` is what a bench's I/O controller does with the datagrams it
receives (docs/hardware-link.md); the emulator runs it in real time, the tests frame by
frame.

* A session belongs to one host, opened in three frames: a HELLO is answered by a
  CHALLENGE (a cookie that only this device can make, for this host's address and nonce,
  valid for one or two seconds), and only a HELLO that carries a cookie still valid and
  never used opens the session (WELCOME, a fresh random session id). A HELLO captured
  and replayed later opens nothing. From then on only frames from that address, of that
  session, sealed with the session's own key (on a keyed link), count. Everything else
  is ignored and counted (``ignored``, reported in every sensor frame). A HELLO from
  another address is answered "busy" while the session lives; the session ends with a
  BYE from its host, or once the host has been silent for ``session_timeout`` periods
  (the bench is in its safe state long before).
* **Freshness.** Host-executed, every command names the sample it answers, and only a
  command newer than every command already taken counts: an enabling one for the
  present sample, a stop or a disable for any sample up to the present. Device-executed,
  the host's HEARTBEAT carries a counter that only grows; a run heartbeat must also name
  a sample the device sent within its heartbeat timeout. A replayed frame is stale and
  is ignored, whatever it says.
* An emergency stop or a disable that is fresh is obeyed at once. A command that is not
  finite or is beyond ``u_max`` sends the device to its safe state with the fault and
  bad-command bits.
* The emergency stop, the watchdog and the fault latch: the device stays in its safe
  state until its host sends a disable (a command with neither enable nor emergency
  stop), which resets them, and then enables again.
* No valid command for ``watchdog_periods`` periods (device-executed: no fresh run
  heartbeat for ``heartbeat_periods``): the safe state, the watchdog bit.

A HELLO may ask for a **device-executed** session (``MODE_DEVICE``), if the device can
(``can_execute``: the WELCOME says so). The device then runs the controller step itself
from jobs its host sends ahead (:mod:`fatigue_bench.emulator.executor`), checks the job's
safety limits every sample, and sends TELEMETRY frames of what it did instead of sensor
frames.
"""

from __future__ import annotations

import hashlib
import hmac
import math
import secrets
import struct
from dataclasses import dataclass, field

from ..link import protocol as P
from .executor import Executor, Telemetry

LATCHED = P.ST_ESTOP | P.ST_WATCHDOG | P.ST_FAULT | P.ST_BAD_COMMAND | P.ST_LIMIT
#: a cookie is valid in the epoch it was made in and the next one (periods an epoch)
COOKIE_PERIODS = 1000
CHUNK = struct.Struct("<II")  # a JOB_DATA chunk's offset and count, after the header
#: RESENDs a device answers in one period (a replayed flood cannot flood the host)
RESENDS_PER_PERIOD = 16


@dataclass
class DeviceCounters:
    foreign: int = 0  # datagrams not of the session (or not a valid frame)
    refused_hellos: int = 0  # a HELLO from another host while a session lives
    stale: int = 0  # frames of the session that were not fresh (replayed, or late)
    duplicates: int = 0  # commands for a sample already answered
    bad_commands: int = 0  # not finite, or beyond u_max

    @property
    def ignored(self) -> int:
        return self.foreign + self.refused_hellos + self.stale


@dataclass
class DeviceSession:
    link: P.Link  # the shared key's: the handshake's frames
    u_max: float
    period_us: int
    watchdog_periods: int = 20
    session_timeout: int = 1000
    can_execute: bool = True  # whether it can run device-executed sessions
    heartbeat_periods: int = 100  # a device-executed session's watchdog
    mode: int = P.MODE_HOST
    session: int = 0
    peer: tuple | None = None
    slink: P.Link | None = None  # the session's own key
    status: int = 0
    u: float = 0.0  # the command applied (0: the safe state)
    late: int = 0
    counters: DeviceCounters = field(default_factory=DeviceCounters)
    _quiet: int = 0  # periods without a valid command of the session
    _silent: int = 0  # periods without any frame of the session
    _newest: int = -1  # the seq of the newest command (or heartbeat) taken
    _got: bool = False
    _nonce: int | None = None
    _cookie: int = 0
    _welcome: bytes = b""
    _resends: int = 0  # RESENDs answered this period
    _secret: bytes = field(default_factory=lambda: secrets.token_bytes(32))
    _used: dict = field(default_factory=dict)  # cookie -> its epoch, once it opened a session
    executor: Executor = field(default_factory=Executor)
    telemetry: Telemetry = field(default_factory=Telemetry)

    @property
    def open(self) -> bool:
        return self.session != 0

    @property
    def served(self) -> bool:
        """Whether this period has had its command (or a stop, or a disable)."""
        return self._got

    @property
    def executes(self) -> bool:
        """Whether the session is device-executed."""
        return self.open and self.mode == P.MODE_DEVICE

    def safe_state(self, bits: int = 0) -> None:
        self.u = 0.0
        self.status = (self.status | bits) & ~P.ST_ENABLED
        self.executor.halt()

    def execute(self, meas, sensed_status: int = 0) -> tuple[int, int]:
        """A device-executed period: the controller step on ``meas`` sets the command
        (the safe state on a breached limit, or on a low supply); ``(job, row)`` run
        (job 0: none; row -1: holding on the job's last row)."""
        ex = self.executor
        if sensed_status & P.ST_SUPPLY_LOW and ex.job is not None:
            self.safe_state(P.ST_FAULT)
        if ex.job is None or self.status & LATCHED:
            return 0, -1
        u, row, code = ex.step(meas)
        if code:
            self.safe_state(P.ST_FAULT | P.ST_LIMIT)
            return ex.job_id, row
        self.u = u
        self.status |= P.ST_ENABLED
        return ex.job_id, row

    def receive(self, data: bytes, addr, k: int) -> bytes | None:
        """Take one datagram during sample ``k``; the reply to send back to ``addr``, if any."""
        if self.open and addr == self.peer and self._stale_at_sight(data):
            self.counters.stale += 1  # dropped before its MAC is even checked
            return None
        if self.open and addr == self.peer:
            try:
                f = self.slink.unpack(data)
            except P.FrameError:
                f = None
            if f is not None and f.session == self.session and f.kind != P.HELLO:
                return self._in_session(f, k)
        try:
            f = self.link.unpack(data)
        except P.FrameError:
            self.counters.foreign += 1
            return None
        if f.kind == P.HELLO:
            return self._hello(f, addr, k)
        self.counters.foreign += 1
        return None

    def _stale_at_sight(self, data: bytes) -> bool:
        """Whether a datagram from the host's address would change nothing even if its MAC
        held, from its header alone: a heartbeat or a command not newer than the newest
        taken, a chunk of a job already started, or of the job being assembled that the
        device already has. A replayed flood costs the device little that way."""
        if len(data) < P.HEADER_SIZE + 8:
            return False
        magic, version, kind, session, seq = P.HEADER.unpack_from(data)
        if magic != P.MAGIC or version != P.VERSION or session != self.session:
            return False
        if kind == P.COMMAND and self.mode == P.MODE_HOST:
            return seq < self._newest  # (the newest again is a duplicate, counted as such)
        if kind == P.HEARTBEAT and self.mode == P.MODE_DEVICE:
            return seq <= self._newest
        if kind == P.JOB_DATA:
            offset, count = CHUNK.unpack_from(data, P.HEADER_SIZE)
            return self.executor.has(seq, offset, count)
        return False

    def _in_session(self, f: P.Frame, k: int) -> bytes | None:
        """A frame of the session whose MAC holds; what it asks is done only when it is
        fresh, and only a fresh frame tells that the host is alive (``_silent``): a
        replay never holds a session open for a host that has gone."""
        if f.kind == P.BYE:
            self._close()
        elif f.kind == P.COMMAND and self.mode == P.MODE_HOST:
            self._command(P.as_command(f), k)
        elif self.executes and f.kind == P.HEARTBEAT:
            self._heartbeat(f)
        elif self.executes and f.kind == P.JOB_DATA:
            if self.executor.data(f.seq, f.payload):
                self._silent = 0
            else:
                self.counters.stale += 1
        elif self.executes and f.kind == P.JOB_COMMIT:
            answer = self.executor.commit(f.seq, f.payload)
            if answer is None:
                self.counters.stale += 1
                return None
            return self.slink.pack(P.JOB_READY, self.session, f.seq, *answer)
        elif self.executes and f.kind == P.RESEND and self._resends < RESENDS_PER_PERIOD:
            self._resends += 1
            return self.telemetry.frame(self.slink, self.session, f.seq, self.late,
                                        self.counters.ignored)  # fmt: skip
        else:
            self.counters.foreign += 1
        return None

    # --- the handshake -------------------------------------------------------------
    def _cookie_for(self, addr, nonce: int, epoch: int) -> int:
        data = struct.pack("<Qq", nonce, epoch) + repr(addr).encode()
        return int.from_bytes(hmac.new(self._secret, data, hashlib.sha256).digest()[:8], "little")

    def _hello(self, f: P.Frame, addr, k: int) -> bytes | None:
        _, mode, _, nonce, cookie = f.payload
        if self.open and addr == self.peer and (nonce, cookie) == (self._nonce, self._cookie):
            return self._welcome  # the host did not get the WELCOME: say it again
        epoch = k // COOKIE_PERIODS
        busy = self.open and addr != self.peer
        if busy:
            self.counters.refused_hellos += 1
        fresh = (
            cookie != 0
            and cookie not in self._used
            and cookie
            in (
                self._cookie_for(addr, nonce, epoch),
                self._cookie_for(addr, nonce, epoch - 1),
            )
        )
        if busy or not fresh:  # a first HELLO, a stale or replayed one: a new challenge
            flags = P.CH_BUSY if busy else 0
            new = 0 if busy else self._cookie_for(addr, nonce, epoch)
            return self.link.pack(P.CHALLENGE, 0, 0, flags, self.period_us, 0, nonce, new)
        self._used = {c: e for c, e in self._used.items() if e >= epoch - 1}
        self._used[cookie] = epoch
        # a new session (or its host started again from the same address): safe state first
        self.session, self.peer = P.new_session_id(), addr
        self._nonce, self._cookie = nonce, cookie
        self.slink = self.link.for_session(nonce, cookie, self.session)
        self._quiet = self._silent = 0
        self._newest = -1
        self.safe_state()
        self.mode = mode if self.can_execute and mode == P.MODE_DEVICE else P.MODE_HOST
        self.executor, self.telemetry = Executor(), Telemetry()
        caps = P.CAP_EXECUTE if self.can_execute else 0
        self._welcome = self.link.pack(P.WELCOME, self.session, 0, self.period_us, caps, 0,
                                       nonce, cookie)  # fmt: skip
        return self._welcome

    # --- what the host says --------------------------------------------------------
    def _command(self, c: P.Command, k: int) -> None:
        """A host-executed command: fresh when newer than every command taken, and not
        ahead of the present sample; an enabling one only for the present sample."""
        enabling = c.flags & P.FL_ENABLE and not c.flags & P.FL_ESTOP
        if enabling and c.seq == k and self._newest == k:
            self.counters.duplicates += 1
            return
        if c.seq <= self._newest or c.seq > k:
            self.counters.stale += 1
            return
        if enabling and c.seq != k:
            self.counters.stale += 1  # late: it answers no sample now
            return
        self._newest = c.seq
        self._got, self._silent = True, 0
        if not self._obey_stop(c.flags, c.u_v):
            if self.status & LATCHED:
                return  # held in the safe state until a disable resets it
            self.u = c.u_v
            self.status |= P.ST_ENABLED

    def _obey_stop(self, flags: int, u_v: float) -> bool:
        """An emergency stop, a bad command or a disable (all fresh): obeyed; whether it
        was one of them."""
        if flags & P.FL_ESTOP:
            self.safe_state(P.ST_ESTOP)
        elif not (math.isfinite(u_v) and abs(u_v) <= self.u_max):
            self.counters.bad_commands += 1
            self.safe_state(P.ST_FAULT | P.ST_BAD_COMMAND)
        elif not flags & P.FL_ENABLE:  # a disable: the safe state, and the latches reset
            self.safe_state()
            self.status &= ~LATCHED
        else:
            return False
        return True

    def _heartbeat(self, f: P.Frame) -> None:
        """A device-executed session's heartbeat: its counter must grow; a run heartbeat
        must also name a sample sent within the heartbeat timeout."""
        flags, job, seen, _ = f.payload
        now = self.telemetry.k
        if f.seq <= self._newest:
            self.counters.stale += 1
            return
        running = flags & P.FL_RUN and flags & P.FL_ENABLE and not flags & P.FL_ESTOP
        if running and not now - self.heartbeat_periods <= seen <= now:
            self.counters.stale += 1  # delayed past its time: the host may be gone
            return
        self._newest = f.seq
        self._got, self._silent = True, 0
        if self._obey_stop(flags if not running else P.FL_ENABLE, 0.0):
            return
        if running and not self.status & LATCHED:
            self.executor.start(job)

    def end_period(self) -> None:
        """After the period's wait for its command: the watchdog and the session's life."""
        self._resends = 0
        if not self.open:
            return
        if self._got:
            self._quiet = 0
        else:
            self._quiet += 1
            self.late += self.mode == P.MODE_HOST  # device-executed: the device's overruns
        self._got = False
        limit = self.heartbeat_periods if self.mode == P.MODE_DEVICE else self.watchdog_periods
        if self._quiet >= limit:
            self.safe_state(P.ST_WATCHDOG)
        self._silent += 1
        if self._silent >= self.session_timeout:
            self._close()

    def _close(self) -> None:
        self.session, self.peer, self._nonce, self.slink = 0, None, None, None
        self.safe_state()
