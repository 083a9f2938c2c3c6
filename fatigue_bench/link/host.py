"""The host side of a campaign over the hardware link: the same controller step, in real time.

:class:`LinkedBench` has the interface of :class:`~fatigue_bench.campaign.engine.SimulatedBench`
(``run_cycle``, ``snapshot``, ``restore``), so the runner, the statistics and the
reports are the same. It records only what a real bench gives: the sensed signals;
where the simulation records a true signal (the contact force, the velocity) it
records the load cell and the velocity estimate.
"""

from __future__ import annotations

import gc
import math
import socket
import sys
import threading
import time

import numpy as np

from ..campaign.engine import CycleResult
from ..campaign.kernel import (
    N_REC,
    REC_DH,
    REC_FC,
    REC_FCPK,
    REC_FEST,
    REC_LOAD,
    REC_MODE,
    REC_PN,
    REC_PNM,
    REC_PP,
    REC_PPM,
    REC_SPOOL,
    REC_U,
    REC_UFB,
    REC_ULAW,
    REC_UOFF,
    REC_V,
    REC_VH,
    REC_Y,
    REC_YM,
)
from ..campaign.statistics import cycle_statistics
from ..control.design import design_controller
from ..control.pack import controller_constants, reference_rows
from ..control.step import (
    R_AD,
    R_JD,
    R_VD,
    R_YD,
    S_DH,
    S_MODE,
    S_OFF,
    S_UFB,
    S_ULAW,
    S_VH,
    controller_step,
    force_eq7,
    new_state,
)
from ..plant.params import BenchParams
from ..plant.sensors import N_MEAS
from ..profile.schema import Profile
from ..references.cycle import build_cycle
from ..references.motion import DoubleS
from . import protocol as P


class LinkLost(RuntimeError):
    """No sensor frame for longer than the link timeout."""


class SafetyStop(RuntimeError):
    """A safety limit was breached; the bench has been sent to its safe state."""


# status bits that end a run: the device is in its safe state or cannot go on
DEVICE_STOPS = (
    (P.ST_ESTOP, "the device reports an emergency stop"),
    (P.ST_WATCHDOG, "the device's watchdog tripped (commands stopped reaching it)"),
    (P.ST_FAULT, "the device reports a fault"),
    (P.ST_SUPPLY_LOW, "the device reports the supply pressure low"),
)
# frames answered before the status bits count: a device waits in its safe state
# (watchdog, emergency stop) until the first enabling command of a session
ARM_FRAMES = 3
# homing, before the first cycle of a session: a double-S from where the carriage is to
# the cycle's start at this share of the profile's speed and acceleration, then a rest
HOMING_SHARE = 0.5
SETTLE_S = 0.3

# Python's default switch interval (5 ms) lets one thread hold the interpreter for five
# periods: past a device's watchdog
SWITCH_INTERVAL_S = 2e-4


def _motion_rows(rest: np.ndarray, y, v=0.0, a=0.0, j=0.0) -> np.ndarray:
    """Copies of the reference row ``rest`` with the motion references ``y_d, v_d, a_d, j_d``
    set (scalars or arrays, one row per value of ``y``)."""
    y = np.atleast_1d(np.asarray(y, dtype=float))
    rows = np.repeat(rest[None, :], y.size, axis=0)
    rows[:, R_YD], rows[:, R_VD], rows[:, R_AD], rows[:, R_JD] = y, v, a, j
    return rows


def device_stop(status: int) -> str:
    """Why the device's status bits end the run, or ''."""
    return "; ".join(why for bit, why in DEVICE_STOPS if status & bit)


def safety_breach(safety, meas: np.ndarray, y_d: float, position_mode: bool) -> str:
    """The first safety limit the sensed signals break, or ''."""
    y, pp, pn, load = meas
    if not safety.position_min_m <= y <= safety.position_max_m:
        return (
            f"position {y * 1e3:.1f} mm outside the window [{safety.position_min_m * 1e3:g}, "
            f"{safety.position_max_m * 1e3:g}] mm"
        )
    if max(pp, pn) > safety.max_pressure_pa:
        return (
            f"chamber pressure {max(pp, pn) / 1e5:.2f} bar above "
            f"{safety.max_pressure_pa / 1e5:g} bar"
        )
    if load == load and load > safety.max_contact_force_n:
        return f"load {load:.0f} N above {safety.max_contact_force_n:g} N"
    if position_mode and abs(y - y_d) > safety.max_following_error_m:
        return (
            f"following error {abs(y - y_d) * 1e3:.1f} mm above "
            f"{safety.max_following_error_m * 1e3:g} mm"
        )
    return ""


class LinkedBench:
    """A bench behind the hardware link at ``host:port``."""

    ages = False
    learns = False

    def __init__(self, profile: Profile, host: str, port: int, timeout_s: float | None = None):
        timeout_s = profile.safety.link_timeout_s if timeout_s is None else timeout_s
        self.profile = profile
        self.bench = BenchParams.from_bench(profile.bench)
        self.reference = build_cycle(profile, self.bench)
        self.design = design_controller(profile, self.bench)
        self._c = controller_constants(profile, self.bench, self.design)
        self._refs = reference_rows(self.reference, self.design)
        self._pn = self.bench.to_array()
        self._rec = np.zeros((self.reference.n, N_REC))
        self.st = new_state()
        self.next_cycle = 1
        self.damage = 0.0
        self.timeout_s = timeout_s
        self.peer = (host, port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.settimeout(timeout_s)
        self.sock.connect(self.peer)
        self._expected = None
        self._lost_window = np.zeros(100, dtype=bool)
        # load (or, with a cold cache, compile) what runs every sample now: the device
        # streams from our hello on, and a second spent compiling trips its watchdog
        controller_step(
            new_state(), np.array([0.0, 4e5, 4e5, 0.0]), self._refs[0], self._c, self._pn
        )
        force_eq7(4e5, 4e5, self._c)
        self.partial: tuple[int, np.ndarray] | None = None  # the cycle a stop cut short
        self._answered = 0  # frames answered with an enabling command this session
        self.homing: dict | None = None
        self._lost_in_cycle = 0
        self._between: threading.Thread | None = None
        self._between_stop = threading.Event()
        self._between_error: Exception | None = None
        # soft real time in Python: any other thread (the progress display, the one that
        # serves the bench between cycles) gets and gives back the interpreter within a
        # period, and the garbage collector no longer walks what is loaded already
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        gc.freeze()

    # the resumable state is the controller's (the bench itself goes on physically)
    def snapshot(self) -> np.ndarray:
        return np.concatenate([[float(self.next_cycle), 0.0], self.st])

    def restore(self, snap: np.ndarray) -> None:
        self.next_cycle = int(snap[0])
        self.st = np.asarray(snap[2:], dtype=float).copy()

    @property
    def snapshot_size(self) -> int:
        return 2 + self.st.size

    def _receive(self) -> P.Sensor:
        # the first frame may take the device a moment (connect), later ones may not
        self.sock.settimeout(self.timeout_s if self._expected is not None else 5.0)
        while True:
            try:
                data = self.sock.recv(64)
            except (TimeoutError, ConnectionRefusedError):
                raise LinkLost(
                    f"no sensor frame from {self.peer[0]}:{self.peer[1]} for "
                    f"{self.timeout_s * 1e3:.0f} ms"
                ) from None
            try:
                return P.unpack_sensor(data)
            except P.FrameError:
                continue

    def run_cycle(self) -> CycleResult:
        n = self.next_cycle
        ref, refs, c, st, rec = self.reference, self._refs, self._c, self.st, self._rec
        self._stop_serving_between()
        if self._between_error is not None:  # no sample of cycle n was run
            raise self._between_error
        meas = np.zeros(N_MEAS)
        arrivals = np.empty(ref.n)
        contact_threshold = max(5.0 * self.profile.bench.sensors.load_cell_noise_n, 1.0)
        if self._expected is None:  # hello: the device starts streaming when we are ready
            self.sock.send(P.pack_command(P.Command(0, P.FL_HEARTBEAT, 0.0)))
        if self._answered == 0:
            self._home(meas)
        self._lost_in_cycle = 0
        late_start = None
        for k in range(ref.n):
            try:
                s, u, arrivals[k] = self._exchange(refs[k], meas)
            except SafetyStop as stop:
                self.partial = (n, rec[:k].copy())
                raise SafetyStop(f"safety limit at cycle {n}, sample {k}: {stop}") from None
            late_start = s.late if late_start is None else late_start
            # contact: the load cell above five sigma of its noise (the rest is noise, not load)
            load = 0.0 if np.isnan(s.load_n) or s.load_n < contact_threshold else s.load_n
            r = rec[k]
            r[REC_Y], r[REC_YM], r[REC_PP], r[REC_PPM] = s.y_m, s.y_m, s.p_p_pa, s.p_p_pa
            r[REC_PN], r[REC_PNM], r[REC_LOAD] = s.p_n_pa, s.p_n_pa, s.load_n
            r[REC_FC] = r[REC_FCPK] = max(load, 0.0)
            r[REC_V], r[REC_VH], r[REC_DH] = st[S_VH], st[S_VH], st[S_DH]
            r[REC_U], r[REC_MODE] = u, st[S_MODE]
            r[REC_FEST] = force_eq7(s.p_p_pa, s.p_n_pa, c)
            r[REC_ULAW], r[REC_UOFF], r[REC_UFB], r[REC_SPOOL] = (
                st[S_ULAW],
                st[S_OFF],
                st[S_UFB],
                np.nan,
            )
        self.next_cycle += 1
        self._serve_between(refs[-1])
        sens = self.profile.bench.sensors
        stats = cycle_statistics(
            n,
            rec,
            ref,
            self.bench.u_max_v,
            self.profile.references.force.plateau_n,
            sens.position_resolution_m,
            sens.load_cell,
        )
        jitter = np.abs(np.diff(arrivals) - ref.dt) * 1e6
        stats.update(
            jitter_p50_us=float(np.percentile(jitter, 50)),
            jitter_p99_us=float(np.percentile(jitter, 99)),
            jitter_max_us=float(jitter.max()),
            lost_frames=float(self._lost_in_cycle),
            late_commands=float(s.late - late_start),
        )
        return CycleResult(n, stats, rec)

    def _home(self, meas: np.ndarray) -> None:
        """Bring the bench from wherever the session finds it to the cycle's start, under
        position control, before the first cycle: a double-S at ``HOMING_SHARE`` of the
        profile's speed and acceleration, then ``SETTLE_S`` at rest. Nothing of it is
        recorded in a cycle; ``self.homing`` says what it did."""
        rest, dt = self._refs[0], self.reference.dt
        start = float(rest[R_YD])
        try:
            s, _, _ = self._exchange(lambda s: _motion_rows(rest, s.y_m)[0], meas)  # hold there
            y0 = s.y_m
            pos = self.profile.references.position
            dist = abs(start - y0)
            moving = np.empty((0, rest.size))
            if dist > 1e-7:
                # triangular acceleration (j = a^2/v): a move of d reaches v <= sqrt(a d / 2)
                a = HOMING_SHARE * pos.a_max_m_s2
                v = min(HOMING_SHARE * pos.v_max_m_s, 0.999 * math.sqrt(a * dist / 2))
                move = DoubleS(y0, start, v, a, a * a / v)
                moving = _motion_rows(rest, *move.sample(np.arange(0.0, move.duration_s, dt)))
            rows = np.vstack([moving, _motion_rows(rest, np.full(round(SETTLE_S / dt), start))])
            for row in rows:
                self._exchange(row, meas)
        except SafetyStop as stop:
            raise SafetyStop(f"homing to the start position: {stop}") from None
        self.homing = {"from_m": y0, "to_m": start, "duration_s": len(rows) * dt}

    def _exchange(self, row, meas: np.ndarray) -> tuple[P.Sensor, float, float]:
        """Answer the next sensor frame with the controller's command for reference ``row``
        (a row, or a function of the frame giving it); return the frame, the command and
        when the frame arrived.

        Raises :class:`SafetyStop` (after sending the device to its safe state) when the
        sensed signals, the lost frames or the device's status end the run.
        """
        s = self._receive()
        arrival = time.perf_counter()
        gap = s.seq - self._expected if self._expected is not None else 0
        if gap > 0:
            self._lost_in_cycle += gap
        g = min(max(gap, 0), self._lost_window.size - 1)
        self._lost_window = np.roll(self._lost_window, 1 + g)
        self._lost_window[:g] = True
        self._lost_window[g] = False
        self._expected = s.seq + 1
        meas[0], meas[1], meas[2], meas[3] = s.y_m, s.p_p_pa, s.p_n_pa, s.load_n
        if callable(row):
            row = row(s)
        st = self.st
        u = controller_step(st, meas, row, self._c, self._pn)
        why = device_stop(s.status) if self._answered >= ARM_FRAMES else ""
        if not why:
            why = safety_breach(self.profile.safety, meas, row[0], st[S_MODE] < 0.5)
        if not why and self._lost_window.mean() > self.profile.safety.max_lost_fraction:
            why = (
                f"{self._lost_window.mean():.0%} of the last 100 sensor frames lost "
                f"(limit {self.profile.safety.max_lost_fraction:.0%})"
            )
        if why:
            self.close()  # the safe state at once
            raise SafetyStop(why)
        self.sock.send(P.pack_command(P.Command(s.seq, P.FL_ENABLE, u)))
        self._answered += 1
        return s, u, arrival

    def _serve_between(self, row: np.ndarray) -> None:
        """Keep answering the device while the runner writes the cycle away: the bench
        rests on ``row`` (the end of the cycle) under control, its watchdog never trips,
        and the next cycle starts on a fresh frame rather than on a backlog."""
        self._between_stop.clear()
        self._between_error = None

        def serve() -> None:
            meas = np.zeros(N_MEAS)
            try:
                while not self._between_stop.is_set():
                    self._exchange(row, meas)
            except (LinkLost, SafetyStop) as exc:
                self._between_error = type(exc)(
                    f"between cycles {self.next_cycle - 1} and {self.next_cycle}: {exc}"
                )

        self._between = threading.Thread(target=serve, name="link-between-cycles", daemon=True)
        self._between.start()

    def _stop_serving_between(self) -> None:
        if self._between is not None:
            self._between_stop.set()
            self._between.join()
            self._between = None

    def close(self) -> None:
        """Ask the device for its safe state, then let go of the link."""
        if threading.current_thread() is not self._between:
            self._stop_serving_between()
        if self.sock.fileno() < 0:
            return
        try:
            for _ in range(3):  # UDP: say it more than once
                self.sock.send(P.pack_command(P.Command(self._expected or 0, P.FL_ESTOP, 0.0)))
        except OSError:
            pass
        self.sock.close()
