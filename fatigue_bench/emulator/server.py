"""The simulated bench served in real time behind the hardware link (the device side).

It is the clock: every period it samples the plant's sensors, sends the sensor frame
to the session's host, waits up to 0.8 T for the command that answers it, applies it
(or holds the last one and counts it late), and advances the plant one period. What
it obeys, and from whom, is :class:`~fatigue_bench.emulator.device.DeviceSession`'s: one
host per session, only fresh frames obeyed, the safe state on a bad
command or when commands stop. It runs before and between sessions too (the carriage
coasts in its safe state), from the first datagram it receives.
"""

from __future__ import annotations

import gc
import ipaddress
import select
import socket
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..campaign import assembly
from ..drive.limits import limit_values
from ..link import protocol as P
from ..link.job import Job
from ..plant.sensors import M_F, M_PN, M_PP, M_Y, N_MEAS
from ..profile.schema import Profile
from ..sim.served import ServedPlant
from .device import DeviceSession
from .executor import Executor


@dataclass
class EmulatorOptions:
    """The device's watchdog, and faults to inject (for testing the host's reactions)."""

    watchdog_periods: int = 20
    heartbeat_periods: int = 100  # the watchdog of a device-executed session
    max_samples: int | None = None  # stop after this many samples (tests)
    loss: float = 0.0  # share of sensor frames dropped at random
    duplicate: float = 0.0  # share of sensor frames sent twice
    reorder: float = 0.0  # share of sensor frames held back and sent after the next one
    delay_s: float = 0.0  # transit latency of each sensor frame (the device's clock goes on)
    freeze_position_after_s: float | None = None  # the encoder stops updating
    supply_drop_after_s: float | None = None  # the supply pressure falls ...
    supply_drop_to_pa: float = 3.0e5  # ... to this
    disconnect_after_s: float | None = None  # the device stops answering
    start_m: float | None = None  # where the carriage waits (default: the cycle's start)


#: a device with no session open waits this long at most for a datagram
IDLE_WAIT_S = 0.02

# the command is polled for this long after the sensor frame went out (a process woken
# by its arrival can take hundreds of us to run on a virtual machine's idle CPU)
SPIN_S = 3e-4


def _wait_until(t: float) -> None:
    """Sleep to 0.3 ms before ``t``, then spin (a sleep may overshoot by tens of us)."""
    while True:
        left = t - time.perf_counter()
        if left <= 0:
            return
        if left > 3e-4:
            time.sleep(left - 3e-4)


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def bind_warning(host: str, allow_remote: bool, keyed: bool, insecure_no_key: bool) -> str:
    """Whether the device may serve on ``host``: '' for loopback, a warning to print for
    another address it may serve on; ValueError (why, and what to do) when it may not."""
    if _is_loopback(host):
        return ""
    if not allow_remote:
        raise ValueError(
            f"{host} is not a loopback address: anyone who reaches it could open a session "
            "and drive the bench. Serve on 127.0.0.1, or give --allow-remote (with a key)"
        )
    if not keyed and not insecure_no_key:
        raise ValueError(
            f"serving on {host} needs a shared key, so that only the hosts that hold it "
            f"drive the bench: put it in a file named by {P.KEY_FILE_ENV} (or in "
            f"{P.KEY_ENV}) on both ends, or give --insecure-no-key on a closed network"
        )
    if not keyed:
        return (
            f"warning: serving on {host} without a key: any machine that reaches this "
            "address can open a session when none is open and drive the bench"
        )
    return f"serving on {host}; only hosts with the shared key can open a session"


class Emulator:
    def __init__(
        self,
        profile: Profile,
        host: str,
        port: int,
        options: EmulatorOptions | None = None,
        key: bytes | None = None,
    ):
        self.profile = profile
        self.options = options or EmulatorOptions()
        start = self.options.start_m
        self.plant = ServedPlant(
            profile, start if start is not None else profile.references.position.start_m
        )
        self.device = DeviceSession(
            P.Link(key),
            u_max=self.plant.bench.u_max_v,
            period_us=round(profile.control.sample_period_s * 1e6),
            watchdog_periods=self.options.watchdog_periods,
            heartbeat_periods=self.options.heartbeat_periods,
        )
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.address = self.sock.getsockname()
        self._warm()

    @property
    def late(self) -> int:
        return self.device.late

    def _warm(self) -> None:
        """Load the compiled plant and step now, not when the first sample is due."""
        self.plant.warm()
        # the controller step a device-executed session runs, on the profile's own job
        ctl = assembly.controller(self.profile)
        ex = Executor()
        ex.pending = (1, Job(limit_values(self.profile.safety), ctl.c, ctl.p_nom, ctl.st,
                             ctl.refs[:2], True))  # fmt: skip
        ex.start(1)
        ex.step(np.array([0.0, 3e5, 3e5, 0.0]))

    def serve(self) -> None:
        """Wait for the first datagram, then run the plant in real time.

        Long because it is the device's one real-time loop: every period it injects the
        faults asked for, senses, sends, awaits the command and steps the plant, in that
        order; split up, that timeline would be scattered over functions. While no
        session is open it waits for a datagram without spinning (:meth:`_idle`)."""
        o, dev = self.options, self.device
        dt = self.profile.control.sample_period_s
        meas = np.zeros(N_MEAS)
        gc.collect()
        gc.freeze()  # what is loaded stays out of the collector's walks: no pauses of ms
        self.sock.settimeout(None)
        data, addr = self.sock.recvfrom(2048)  # the clock starts with the first datagram
        self.sock.setblocking(False)
        self._reply(dev.receive(data, addr, 0), addr)
        self.rng = np.random.default_rng(self.profile.campaign.seed + 1)
        frozen_y = None
        self.in_transit: deque[tuple[float, bytes, tuple]] = deque()  # (due, frame, to)
        self.held_back: bytes | None = None  # a frame sent after the next one (reordering)
        self._t0 = t0 = time.perf_counter()
        k = 0
        while o.max_samples is None or k < o.max_samples:
            t = k * dt
            if o.disconnect_after_s is not None and t >= o.disconnect_after_s:
                return
            if not dev.open and not self.in_transit:
                k = self._idle(k)
                continue
            supply = self._faults(t)
            self.plant.sense(k, meas)
            if o.freeze_position_after_s is not None and t >= o.freeze_position_after_s:
                frozen_y = meas[M_Y] if frozen_y is None else frozen_y
                meas[M_Y] = frozen_y
            sent = time.perf_counter()
            t_us = int((sent - t0) * 1e6)
            if dev.executes:  # the device runs the controller step itself
                self._drain(k)
                job, row = dev.execute(meas, supply)
                added = dev.telemetry.add(dev.status | supply, job, row, t_us, meas, dev.u)
                if added and dev.open:  # (a BYE taken in the drain may have ended it)
                    k0 = dev.telemetry.k - P.TELEMETRY_SAMPLES
                    ignored = dev.counters.ignored
                    self._emit(dev.telemetry.frame(dev.slink, dev.session, k0, dev.late, ignored))
            elif dev.open:
                self._emit(
                    dev.slink.sensor(
                        dev.session,
                        P.Sensor(k, dev.status | supply, dev.late, dev.counters.ignored, t_us,
                                 meas[M_Y], meas[M_PP], meas[M_PN], float(meas[M_F])),
                    )
                )  # fmt: skip
            self._deliver(time.perf_counter())
            if not dev.executes:
                self._await_command(k, t0 + (k + 0.8) * dt)
            dev.end_period()
            self._step_plant()
            k += 1
            # device-executed, the command is always the period's own (the plant runs in
            # its own time): a late start shows in the sampling jitter, not as lateness
            _wait_until(t0 + k * dt)
        return

    def _faults(self, t: float) -> int:
        """The supply's fault, from its time on: the status bit it sets."""
        o = self.options
        if o.supply_drop_after_s is not None and t >= o.supply_drop_after_s:
            self.plant.drop_supply(o.supply_drop_to_pa)
            return P.ST_SUPPLY_LOW
        return 0

    def _step_plant(self) -> None:
        """One period of the plant under the command applied."""
        self.plant.step(self.device.u)

    def _idle(self, k: int) -> int:
        """No session: wait for a datagram (at most IDLE_WAIT_S, without spinning), then
        run the plant for the periods that passed (in its safe state: the carriage coasts
        to rest); the sample number to go on from. A datagram that came is taken at it."""
        o, dev, dt = self.options, self.device, self.profile.control.sample_period_s
        ready, _, _ = select.select([self.sock], [], [], IDLE_WAIT_S)
        now = int((time.perf_counter() - self._t0) / dt)
        while k < now and (o.max_samples is None or k < o.max_samples):
            if o.disconnect_after_s is not None and k * dt >= o.disconnect_after_s:
                return k
            self._faults(k * dt)
            dev.end_period()
            self._step_plant()
            k += 1
        if ready:
            self._drain(k)
        return k

    def _emit(self, frame: bytes) -> None:
        """Send ``frame`` to the session's host, through the faults asked for."""
        o = self.options
        copies = [] if o.loss and self.rng.random() < o.loss else [frame]
        if copies and o.duplicate and self.rng.random() < o.duplicate:
            copies.append(frame)
        if copies and o.reorder and self.held_back is None and self.rng.random() < o.reorder:
            self.held_back, copies = frame, []
        elif copies and self.held_back is not None:
            copies.append(self.held_back)
            self.held_back = None
        now = time.perf_counter()
        self.in_transit.extend((now + o.delay_s, f, self.device.peer) for f in copies)

    def _deliver(self, now: float) -> None:
        """Send what is due by ``now`` (to the host it was meant for, if still the one)."""
        while self.in_transit and self.in_transit[0][0] <= now:
            _, f, to = self.in_transit.popleft()
            if to == self.device.peer:
                self._send(f, to)

    def _drain(self, k: int) -> None:
        """Take every datagram waiting (a device-executed period waits for none)."""
        while True:
            try:
                data, addr = self.sock.recvfrom(2048)
            except BlockingIOError:
                return
            self._reply(self.device.receive(data, addr, k), addr)

    def _reply(self, reply: bytes | None, addr) -> None:
        if reply is not None:
            self._send(reply, addr)

    def _send(self, data: bytes, addr) -> None:
        try:
            self.sock.sendto(data, addr)
        except OSError:  # a full buffer, a host gone: the frame is lost, the clock goes on
            pass

    def _await_command(self, k: int, deadline: float) -> None:
        """Take every datagram until the period has its command, or until ``deadline``."""
        spin_until = time.perf_counter() + SPIN_S
        while not self.device.served:
            try:
                data, addr = self.sock.recvfrom(2048)
            except BlockingIOError:
                now = time.perf_counter()
                if now >= deadline:
                    return
                if now >= spin_until:  # late already: wait without burning the CPU
                    # select() waits to the microsecond (a socket's timeout: to the ms)
                    select.select([self.sock], [], [], deadline - now)
                continue
            self._reply(self.device.receive(data, addr, k), addr)

    def close(self) -> None:
        self.sock.close()
