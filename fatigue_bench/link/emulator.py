"""The simulated bench served in real time behind the hardware link (the device side).

It is the clock: every period it samples the plant's sensors, sends the sensor
frame, waits up to 0.8 T for the command that answers it, applies it (or holds
the last one and counts it late), and advances the plant one period. With no
command for ``watchdog_periods`` periods it goes to the safe state (0 V) by itself.
A command frame from another address is a new host (a resumed run): the frames go
to it from then on.
"""

from __future__ import annotations

import socket
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..campaign.damage import next_damage, stiffness
from ..plant.integrator import advance
from ..plant.model import contact_force
from ..plant.params import P_KS, P_PS, X_V, X_Y, BenchParams
from ..plant.sensors import M_F, M_PN, M_PP, M_Y, N_MEAS, SensorParams, measure, noise_stream
from ..plant.simulate import held_state
from ..profile.schema import Profile
from . import protocol as P


@dataclass
class EmulatorOptions:
    """The device's watchdog, and faults to inject (for testing the host's reactions)."""

    watchdog_periods: int = 20
    max_samples: int | None = None  # stop after this many samples (tests)
    loss: float = 0.0  # share of sensor frames dropped at random
    delay_s: float = 0.0  # transit latency of each sensor frame (the device's clock goes on)
    freeze_position_after_s: float | None = None  # the encoder stops updating
    supply_drop_after_s: float | None = None  # the supply pressure falls ...
    supply_drop_to_pa: float = 3.0e5  # ... to this
    disconnect_after_s: float | None = None  # the device stops answering
    start_m: float | None = None  # where the carriage waits (default: the cycle's start)


class AgeingSpecimen:
    """The emulated specimen's damage law, on the device: each load cycle (a contact, from
    its start to its release) adds the damage of its peak force, and the stiffness falls
    for the next one (the same law as the simulated bench's, ``campaign/damage.py``)."""

    def __init__(self, profile: Profile, p: np.ndarray):
        s = profile.bench.structure
        self.on = s.kind == "specimen" and s.damage.enabled
        self.law, self.k0, self.p = s.damage, s.stiffness_n_m, p
        self.damage, self.peak = 0.0, 0.0

    def feel(self, force_n: float) -> None:
        if not self.on:
            return
        if force_n > 0.0:
            self.peak = max(self.peak, force_n)
            return
        if self.peak > 0.0:  # the contact has ended: one load cycle
            d = self.law
            self.damage = next_damage(
                self.peak, self.damage, d.reference_force_n, d.reference_cycles, d.exponent
            )
            self.p[P_KS] = stiffness(self.k0, self.damage)
            self.peak = 0.0


def _wait_until(t: float) -> None:
    """Sleep to 0.3 ms before ``t``, then spin (soft real time)."""
    while True:
        left = t - time.perf_counter()
        if left <= 0:
            return
        if left > 3e-4:
            time.sleep(left - 3e-4)


class Emulator:
    def __init__(
        self, profile: Profile, host: str, port: int, options: EmulatorOptions | None = None
    ):
        self.profile = profile
        self.options = options or EmulatorOptions()
        self.bench = BenchParams.from_bench(profile.bench)
        self.sensors = SensorParams.from_profile(profile.bench.sensors)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.address = self.sock.getsockname()
        self.peer = None
        self.late = 0
        self.status = 0
        self._warm()

    def _warm(self) -> None:
        """Load the compiled plant now, not when the first sample is due."""
        x = held_state(self.bench, 0.0)
        measure(
            x, self.bench.to_array(), self.sensors.to_array(), np.zeros(N_MEAS), np.zeros(N_MEAS)
        )
        advance(
            x,
            0.0,
            self.bench.to_array(),
            self.profile.control.sample_period_s,
            self.profile.control.substeps,
        )

    def serve(self) -> None:
        """Wait for the host's first frame, then run the plant in real time.

        Long because it is the device's one real-time loop: every period it injects the
        faults asked for, senses, sends, awaits the command and steps the plant, in that
        order; split up, that timeline would be scattered over functions."""
        p, s = self.bench.to_array(), self.sensors.to_array()
        o = self.options
        x = held_state(
            self.bench,
            o.start_m if o.start_m is not None else self.profile.references.position.start_m,
        )
        dt = self.profile.control.sample_period_s
        substeps = self.profile.control.substeps
        meas = np.zeros(N_MEAS)
        block = 10_000
        seed = self.profile.campaign.seed
        self.sock.settimeout(None)
        data, self.peer = self.sock.recvfrom(64)  # the host's hello (any command frame)
        u, quiet, k = 0.0, 0, 0
        t0 = time.perf_counter()
        noise = noise_stream(seed, 10_000_000, block)
        rng = np.random.default_rng(seed + 1)
        frozen_y = None
        specimen = AgeingSpecimen(self.profile, p)
        in_transit: deque[tuple[float, bytes]] = deque()  # (due, frame), by --delay-ms
        while o.max_samples is None or k < o.max_samples:
            t = k * dt
            if o.disconnect_after_s is not None and t >= o.disconnect_after_s:
                return
            if o.supply_drop_after_s is not None and t >= o.supply_drop_after_s:
                p[P_PS] = o.supply_drop_to_pa
                self.status |= P.ST_SUPPLY_LOW
            if k % block == 0 and k:
                noise = noise_stream(seed, 10_000_000 + k // block, block)
            measure(x, p, s, noise[k % block], meas)
            if o.freeze_position_after_s is not None and t >= o.freeze_position_after_s:
                frozen_y = meas[M_Y] if frozen_y is None else frozen_y
                meas[M_Y] = frozen_y
            frame = P.Sensor(
                k,
                int((time.perf_counter() - t0) * 1e6),
                self.status,
                self.late,
                meas[M_Y],
                meas[M_PP],
                meas[M_PN],
                float(meas[M_F]),
            )
            sent = time.perf_counter()
            if not (o.loss and rng.random() < o.loss):
                in_transit.append((sent + o.delay_s, P.pack_sensor(frame)))
            while in_transit and in_transit[0][0] <= sent:  # delivered by now
                self.sock.sendto(in_transit.popleft()[1], self.peer)
            got = self._await_command(k, sent + 0.8 * dt)
            if got is None:
                self.late += 1
                quiet += 1
            else:
                quiet = 0
                if got.flags & P.FL_ESTOP or not got.flags & P.FL_ENABLE:
                    self.status = (self.status | P.ST_ESTOP) & ~P.ST_ENABLED
                    u = 0.0
                elif not got.flags & P.FL_HEARTBEAT:
                    self.status = (self.status | P.ST_ENABLED) & ~(P.ST_ESTOP | P.ST_WATCHDOG)
                    u = got.u_v
            if quiet >= self.options.watchdog_periods:
                self.status = (self.status | P.ST_WATCHDOG) & ~P.ST_ENABLED
                u = 0.0  # the safe state
            advance(x, u, p, dt, substeps)
            specimen.feel(contact_force(x[X_Y], x[X_V], p))
            k += 1
            _wait_until(t0 + k * dt)

    def _await_command(self, seq: int, deadline: float):
        while True:
            left = deadline - time.perf_counter()
            if left <= 0:
                return None
            self.sock.settimeout(left)
            try:
                data, addr = self.sock.recvfrom(64)
            except TimeoutError:
                return None
            try:
                cmd = P.unpack_command(data)
            except P.FrameError:
                continue
            if addr != self.peer:  # a new host (a resumed run): stream to it from now on
                self.peer = addr
                continue
            if cmd.seq == seq:
                return cmd

    def close(self) -> None:
        self.sock.close()
