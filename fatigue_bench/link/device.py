"""The device's side of the link protocol, as plain logic: which host it obeys, and what.

:class:`DeviceSession` is what a bench's I/O controller does with the datagrams it
receives (docs/hardware-link.md); the emulator runs it in real time, the tests frame by
frame.

* A session belongs to one host: a HELLO opens it (a fresh random session id in the
  WELCOME), and from then on only frames from that address, of that session, whose MAC
  holds (on a keyed link), count. Everything else is ignored and counted (``ignored``,
  reported in every sensor frame). A HELLO from another address is refused while the
  session lives; the session ends with a BYE from its host, or once the host has been
  silent for ``session_timeout`` periods (the bench is in its safe state long before).
* An emergency stop or a disable from the session's host is obeyed whatever its sequence
  number. So is a command that is not finite or is beyond ``u_max``: it sends the device
  to its safe state with the fault and bad-command bits.
* The emergency stop, the watchdog and the fault latch: the device stays in its safe
  state until its host sends a disable (a command with neither enable nor emergency
  stop), which resets them, and then enables again.
* An enabling command counts for the sample it answers only: a duplicate, a late or an
  early one is ignored.
* No valid command for ``watchdog_periods`` periods: the safe state, the watchdog bit.

A HELLO may ask for a **device-executed** session (``MODE_DEVICE``), if the device can
(``can_execute``: the WELCOME says so). The device then runs the controller step itself
from jobs its host sends ahead (:mod:`fatigue_bench.link.executor`): no command per
sample, a heartbeat (a command with the run flag, naming the job) at least every
``heartbeat_periods`` periods, the job's safety limits checked by the device every
sample, and TELEMETRY frames of what it did instead of sensor frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from . import protocol as P
from .executor import Executor, Telemetry

LATCHED = P.ST_ESTOP | P.ST_WATCHDOG | P.ST_FAULT | P.ST_BAD_COMMAND | P.ST_LIMIT


@dataclass
class DeviceCounters:
    foreign: int = 0  # datagrams not of the session (or not a valid frame)
    refused_hellos: int = 0  # a HELLO from another host while a session lives
    duplicates: int = 0  # commands for a sample already answered
    bad_commands: int = 0  # not finite, or beyond u_max

    @property
    def ignored(self) -> int:
        return self.foreign + self.refused_hellos


@dataclass
class DeviceSession:
    link: P.Link
    u_max: float
    period_us: int
    watchdog_periods: int = 20
    session_timeout: int = 1000
    can_execute: bool = True  # whether it can run device-executed sessions
    heartbeat_periods: int = 100  # a device-executed session's watchdog
    mode: int = P.MODE_HOST
    session: int = 0
    peer: tuple | None = None
    status: int = 0
    u: float = 0.0  # the command applied (0: the safe state)
    late: int = 0
    counters: DeviceCounters = field(default_factory=DeviceCounters)
    _quiet: int = 0  # periods without a valid command of the session
    _silent: int = 0  # periods without any frame of the session
    _answered: int = -1  # the last sample answered
    _got: bool = False
    _nonce: int | None = None
    _welcome: bytes = b""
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
        try:
            f = self.link.unpack(data)
        except P.FrameError:
            self.counters.foreign += 1
            return None
        if f.kind == P.HELLO:
            return self._hello(f, addr)
        if not self.open or addr != self.peer or f.session != self.session:
            self.counters.foreign += 1
            return None
        self._silent = 0
        if f.kind == P.BYE:
            self._close()
        elif f.kind == P.COMMAND:
            self._command(P.as_command(f), k)
        elif self.executes and f.kind == P.JOB_DATA:
            self.executor.data(f.seq, f.payload)
        elif self.executes and f.kind == P.JOB_COMMIT:
            state, detail = self.executor.commit(f.seq, f.payload)
            return self.link.pack(P.JOB_READY, self.session, f.seq, state, detail)
        elif self.executes and f.kind == P.RESEND:
            return self.telemetry.frame(self.link, self.session, f.seq, self.late,
                                        self.counters.ignored)  # fmt: skip
        else:
            self.counters.foreign += 1
        return None

    def _hello(self, f: P.Frame, addr) -> bytes | None:
        nonce = f.payload[2]
        if self.open and addr == self.peer and nonce == self._nonce:
            return self._welcome  # the host did not get the WELCOME: say it again
        if self.open and addr != self.peer:
            self.counters.refused_hellos += 1
            return None
        # a new session (or its host started again from the same address): safe state first
        self.session, self.peer, self._nonce = P.new_session_id(), addr, nonce
        self._quiet = self._silent = 0
        self._answered = -1
        self.safe_state()
        self.mode = f.payload[1] if self.can_execute else P.MODE_HOST
        self.executor, self.telemetry = Executor(), Telemetry()
        caps = P.CAP_EXECUTE if self.can_execute else 0
        self._welcome = self.link.pack(P.WELCOME, self.session, 0, self.period_us, caps, nonce)
        return self._welcome

    def _command(self, c: P.Command, k: int) -> None:
        if c.flags & P.FL_ESTOP:
            self.safe_state(P.ST_ESTOP)
            self._got = True
            return
        if not (math.isfinite(c.u_v) and abs(c.u_v) <= self.u_max):
            self.counters.bad_commands += 1
            self.safe_state(P.ST_FAULT | P.ST_BAD_COMMAND)
            self._got = True
            return
        if not c.flags & P.FL_ENABLE:  # a disable: the safe state, and the latches reset
            self.safe_state()
            self.status &= ~LATCHED
            self._got = True
            return
        if self.mode == P.MODE_DEVICE:
            if c.flags & P.FL_RUN:  # the heartbeat, naming the job to run
                self._got = True
                if not self.status & LATCHED:
                    self.executor.start(c.seq)
            return
        if c.seq != k or self._answered == k:
            if c.seq <= self._answered or self._answered == k:
                self.counters.duplicates += 1
            return  # a duplicate, a late or an early command: it answers no sample now
        self._answered = k
        self._got = True
        if self.status & LATCHED:
            return  # held in the safe state until a disable resets it
        self.u = c.u_v
        self.status |= P.ST_ENABLED

    def end_period(self) -> None:
        """After the period's wait for its command: the watchdog and the session's life."""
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
        self.session, self.peer, self._nonce = 0, None, None
        self.safe_state()
