"""The host side of a campaign over the hardware link: the same controller step, in real time.

:class:`LinkedBench` is a bench backend (:mod:`fatigue_bench.campaign.backend`): the
runner hands it the controller for each cycle and measures, judges and journals as for
the simulated bench. It records only what a real bench gives, the sensed signals; the
record's true-signal columns stay NaN.
"""

from __future__ import annotations

import gc
import math
import socket
import sys
import threading
import time

import numpy as np

from ..campaign.backend import Bench, BenchStop, BenchUnavailable
from ..control.controller import Controller
from ..control.layout import R, S
from ..control.record import REC, clear_truth, record_sample
from ..control.step import controller_step
from ..plant.sensors import N_MEAS
from ..profile.schema import Profile
from ..references.motion import DoubleS
from . import protocol as P


class LinkLost(BenchStop):
    """No sensor frame for longer than the link timeout."""


class SafetyStop(BenchStop):
    """A safety limit was breached; the bench has been sent to its safe state."""


# status bits that end a run: the device is in its safe state or cannot go on
DEVICE_STOPS = (
    (P.ST_ESTOP, "the device reports an emergency stop"),
    (P.ST_WATCHDOG, "the device's watchdog tripped (commands stopped reaching it)"),
    (P.ST_FAULT, "the device reports a fault"),
    (P.ST_SUPPLY_LOW, "the device reports the supply pressure low"),
)
# a device waits in its safe state (watchdog, emergency stop) until the first enabling
# command of a session: its status bits count once it reports itself enabled, and it
# must do so within this many answered frames
ARM_FRAMES = 200
# homing, before the first cycle of a session: a double-S from where the carriage is to
# the cycle's start at this share of the profile's speed and acceleration, then a rest
HOMING_SHARE = 0.5
SETTLE_S = 0.3
#: how long the first sensor frame may take to come (the device's start)
CONNECT_TIMEOUT_S = 5.0

# Python's default switch interval (5 ms) lets one thread hold the interpreter for five
# periods: past a device's watchdog
SWITCH_INTERVAL_S = 2e-4


def _motion_rows(rest: np.ndarray, y, v=0.0, a=0.0, j=0.0) -> np.ndarray:
    """Copies of the reference row ``rest`` with the motion references ``y_d, v_d, a_d, j_d``
    set (scalars or arrays, one row per value of ``y``)."""
    y = np.atleast_1d(np.asarray(y, dtype=float))
    rows = np.repeat(rest[None, :], y.size, axis=0)
    rows[:, R.y_d], rows[:, R.v_d], rows[:, R.a_d], rows[:, R.j_d] = y, v, a, j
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


class LinkedBench(Bench):
    """A bench behind the hardware link at ``host:port``."""

    kind = "udp"
    knows_truth = False

    def __init__(self, profile: Profile, host: str, port: int, timeout_s: float | None = None):
        self.profile = profile
        self.timeout_s = profile.safety.link_timeout_s if timeout_s is None else timeout_s
        self.peer = (host, port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.settimeout(self.timeout_s)
        self._expected = None
        self._lost_window = np.zeros(100, dtype=bool)
        self._answered = 0  # frames answered with an enabling command this session
        self._armed = False  # the device has reported itself enabled this session
        self._lost_in_cycle = 0
        self._between: threading.Thread | None = None
        self._between_stop = threading.Event()
        self._between_error: Exception | None = None
        self._live_st: np.ndarray | None = None
        self._controller: Controller | None = None

    # --- reaching the bench ------------------------------------------------------------
    def connect(self, controller: Controller) -> None:
        """Say hello and wait for the device's first sensor frame (BenchUnavailable when
        none comes); then leave it in its safe state until homing starts."""
        self._controller = controller
        # load (or, with a cold cache, compile) what runs every sample before the device
        # is answered: a second spent compiling would trip its watchdog
        st = controller.st.copy()
        meas = np.array([0.0, 4e5, 4e5, 0.0])
        u = controller_step(st, meas, controller.refs[0].copy(), controller.c, controller.p_nom)
        record_sample(np.zeros(REC.size), meas, u, st, controller.c)
        try:
            self.sock.connect(self.peer)
            self.sock.send(P.pack_command(P.Command(0, P.FL_HEARTBEAT, 0.0)))
            self.sock.settimeout(CONNECT_TIMEOUT_S)
            first = self._receive_first()
            self.sock.send(P.pack_command(P.Command(first.seq, P.FL_ESTOP, 0.0)))
        except OSError as exc:
            raise BenchUnavailable(self._unavailable(f"({exc.strerror or exc})")) from None
        # soft real time in Python: any other thread (the progress display, the one that
        # serves the bench between cycles) gets and gives back the interpreter within a
        # period, and the garbage collector no longer walks what is loaded already
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        gc.freeze()

    def _drain(self) -> None:
        """Drop the frames that came while nobody answered; count gaps from the next one."""
        self.sock.setblocking(False)
        try:
            while True:
                self.sock.recv(64)
        except (BlockingIOError, ConnectionRefusedError):
            pass
        finally:
            self.sock.settimeout(self.timeout_s)
        self._expected = None
        self._lost_window[:] = False
        self._armed = False
        self._answered = 0

    def _unavailable(self, detail: str = "") -> str:
        h, p = self.peer
        return (
            f"no bench answered at {h}:{p} {detail}: is it running and listening there? "
            f"(try 'fatigue-bench emulate PROFILE --listen {h}:{p}')"
        ).replace("  ", " ")

    def _receive_first(self) -> P.Sensor:
        while True:
            try:
                data = self.sock.recv(64)
            except (TimeoutError, ConnectionRefusedError):
                raise BenchUnavailable(
                    self._unavailable(f"within {CONNECT_TIMEOUT_S:g} s")
                ) from None
            try:
                return P.unpack_sensor(data)
            except P.FrameError:
                continue

    def _receive(self) -> P.Sensor:
        self.sock.settimeout(self.timeout_s)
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

    # --- a cycle -------------------------------------------------------------------
    def run_cycle(self, cycle: int, controller: Controller, record: np.ndarray) -> dict:
        self._stop_serving_between(controller)
        if self._between_error is not None:  # no sample of the cycle was run
            raise self._between_error
        ref, refs, c, st = controller.reference, controller.refs, controller.c, controller.st
        meas = np.zeros(N_MEAS)
        arrivals = np.empty(ref.n)
        clear_truth(record)
        self._lost_in_cycle = 0
        late_start = None
        for k in range(ref.n):
            try:
                s, u, arrivals[k] = self._exchange(refs[k], meas, st)
            except BenchStop as stop:
                raise type(stop)(f"at cycle {cycle}, sample {k}: {stop}", samples=k) from None
            late_start = s.late if late_start is None else late_start
            record_sample(record[k], meas, u, st, c)
        self._serve_between(refs[-1], controller)
        jitter = np.abs(np.diff(arrivals) - ref.dt) * 1e6
        return {
            "jitter_p50_us": float(np.percentile(jitter, 50)),
            "jitter_p99_us": float(np.percentile(jitter, 99)),
            "jitter_max_us": float(jitter.max()),
            "lost_frames": float(self._lost_in_cycle),
            "late_commands": float(s.late - late_start),
        }

    def home(self, controller: Controller) -> dict:
        """Bring the bench from wherever the session finds it to the cycle's start, under
        position control, before the first cycle: a double-S at ``HOMING_SHARE`` of the
        profile's speed and acceleration, then ``SETTLE_S`` at rest. Nothing of it is
        recorded in a cycle; what it did goes into the manifest."""
        self._drain()
        rest, dt, st = controller.refs[0], controller.reference.dt, controller.st
        start = float(rest[R.y_d])
        meas = np.zeros(N_MEAS)
        try:
            s, _, _ = self._exchange(lambda s: _motion_rows(rest, s.y_m)[0], meas, st)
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
                self._exchange(row, meas, st)
        except SafetyStop as stop:
            raise SafetyStop(f"homing to the start position: {stop}") from None
        self._serve_between(rest, controller)
        return {"from_m": y0, "to_m": start, "duration_s": len(rows) * dt}

    def _exchange(self, row, meas: np.ndarray, st: np.ndarray) -> tuple[P.Sensor, float, float]:
        """Answer the next sensor frame with the controller's command for reference ``row``
        (a row, or a function of the frame giving it); return the frame, the command and
        when the frame arrived.

        Raises :class:`SafetyStop` (after sending the device to its safe state) when the
        sensed signals, the lost frames or the device's status end the run.
        """
        ctl = self._controller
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
        u = controller_step(st, meas, row, ctl.c, ctl.p_nom)
        self._armed = self._armed or bool(s.status & P.ST_ENABLED)
        why = device_stop(s.status) if self._armed else ""
        if not self._armed and self._answered >= ARM_FRAMES:
            why = (
                f"the device stays in its safe state after {ARM_FRAMES} enabling commands "
                f"({device_stop(s.status) or 'not enabled'})"
            )
        if not why:
            why = safety_breach(self.profile.safety, meas, row[R.y_d], st[S.mode] < 0.5)
        if not why and self._lost_window.mean() > self.profile.safety.max_lost_fraction:
            why = (
                f"{self._lost_window.mean():.0%} of the last 100 sensor frames lost "
                f"(limit {self.profile.safety.max_lost_fraction:.0%})"
            )
        if why:
            self._safe_state()
            raise SafetyStop(why)
        self.sock.send(P.pack_command(P.Command(s.seq, P.FL_ENABLE, u)))
        self._answered += 1
        return s, u, arrival

    # --- between cycles ------------------------------------------------------------
    def _serve_between(self, row: np.ndarray, controller: Controller | None = None) -> None:
        """Keep answering the device while the runner writes the cycle away: the bench
        rests on ``row`` under control on a copy of the controller's state (the runner
        journals the state the cycle ended in), its watchdog never trips, and the next
        cycle starts on a fresh frame rather than on a backlog."""
        ctl = controller or self._controller
        self._between_stop.clear()
        self._between_error = None
        self._live_st = ctl.st.copy()

        def serve() -> None:
            meas = np.zeros(N_MEAS)
            try:
                while not self._between_stop.is_set():
                    self._exchange(row, meas, self._live_st)
            except BenchStop as exc:
                self._between_error = type(exc)(f"between cycles: {exc}")

        self._between = threading.Thread(target=serve, name="link-between-cycles", daemon=True)
        self._between.start()

    def _stop_serving_between(self, controller: Controller | None = None) -> None:
        if self._between is not None:
            self._between_stop.set()
            self._between.join()
            self._between = None
            if controller is not None and self._live_st is not None:
                controller.st[:] = self._live_st  # the state goes on from where it is now

    # --- the end -------------------------------------------------------------------
    def _safe_state(self) -> None:
        try:
            for _ in range(3):  # UDP: say it more than once
                self.sock.send(P.pack_command(P.Command(self._expected or 0, P.FL_ESTOP, 0.0)))
        except OSError:
            pass

    def close(self) -> None:
        """Ask the device for its safe state, then let go of the link."""
        if threading.current_thread() is not self._between:
            self._stop_serving_between()
        if self.sock.fileno() < 0:
            return
        if self._expected is not None:
            self._safe_state()
        self.sock.close()
