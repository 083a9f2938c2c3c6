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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from . import protocol as P

LATCHED = P.ST_ESTOP | P.ST_WATCHDOG | P.ST_FAULT | P.ST_BAD_COMMAND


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

    @property
    def open(self) -> bool:
        return self.session != 0

    @property
    def served(self) -> bool:
        """Whether this period has had its command (or a stop, or a disable)."""
        return self._got

    def safe_state(self, bits: int = 0) -> None:
        self.u = 0.0
        self.status = (self.status | bits) & ~P.ST_ENABLED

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
        else:
            self.counters.foreign += 1
        return None

    def _hello(self, f: P.Frame, addr) -> bytes | None:
        nonce = f.payload[1]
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
        self._welcome = self.link.pack(P.WELCOME, self.session, 0, self.period_us, nonce)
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
            self.late += 1
        self._got = False
        if self._quiet >= self.watchdog_periods:
            self.safe_state(P.ST_WATCHDOG)
        self._silent += 1
        if self._silent >= self.session_timeout:
            self._close()

    def _close(self) -> None:
        self.session, self.peer, self._nonce = 0, None, None
        self.safe_state()
