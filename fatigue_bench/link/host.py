"""The host side of a campaign over the hardware link: the same controller step, in real time.

:class:`LinkedBench` is a bench backend (:mod:`fatigue_bench.campaign.backend`): the
runner hands it the controller for each cycle and measures, judges and journals as for
the simulated bench. It records only what a real bench gives, the sensed signals; the
record's true-signal columns stay NaN.

A session starts with the handshake (HELLO, answered by the device's WELCOME with the
session id), here in the interpreter. From then on a compiled loop
(:mod:`fatigue_bench.link.rt_loop`) answers every sensor frame in its own thread, for the
whole session: cycles and homing moves are jobs posted to it, and between them it holds
the bench at rest under control while the runner writes the cycle away.
"""

from __future__ import annotations

import socket
import struct
import threading
import time

import numpy as np

from ..campaign.backend import Bench, BenchStop, BenchUnavailable
from ..control.controller import Controller
from ..control.layout import REF, R
from ..control.record import REC, clear_truth
from ..drive.homing import homing_rows, longest_homing
from ..drive.limits import breach_text
from ..profile.schema import Profile
from . import protocol as P
from . import realtime, wire
from . import rt_layout as L
from .rt_loop import session_loop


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
#: the device must report itself enabled within this many enabling commands
ARM_FRAMES = 200
#: and acknowledge an emergency stop within this many frames
ACK_FRAMES = 100
#: how long the device may take to answer the HELLO, and how often it is said again
CONNECT_TIMEOUT_S, HELLO_EVERY_S = 5.0, 0.05
JUMP_SLACK = 10  # frames a sample number may run ahead of the time elapsed
#: what a stop during a hold (fatigue-bench pause) is said to have happened in
HOLDING = "during a hold between cycles: "


def _key_array(key: bytes | None) -> np.ndarray:
    """A key as the compiled loops take it (empty: an unkeyed link)."""
    return np.frombuffer(key, np.uint8).copy() if key else np.zeros(0, np.uint8)


def device_stop(status: int) -> str:
    """Why the device's status bits end the run, or ''."""
    return "; ".join(why for bit, why in DEVICE_STOPS if status & bit)


def stop_text(box: np.ndarray, safety, host: str, heard: str = "sensor frame") -> str:
    """Why the loop stopped, in words, from its mailbox (``heard``: what the host takes
    from the device, for a lost link)."""
    code, value, status = int(box[L.LB.stop]), box[L.LB.stop_value], int(box[L.LB.stop_status])
    s = safety
    texts = {
        L.STOP_LOST: f"{value:.0%} of the last 100 sensor frames lost "
        f"(limit {s.max_lost_fraction:.0%})",
        L.STOP_DEVICE: device_stop(status),
        L.STOP_NOT_ARMED: f"the device stays in its safe state after {ARM_FRAMES} enabling "
        f"commands ({device_stop(status) or 'not enabled'})",
        L.STOP_LINK_LOST: f"no {heard} from {host} for {value:.0f} ms",
    }
    why = breach_text(code, value, safety) or texts.get(
        code, f"the link's loop stopped (code {code})"
    )
    if code != L.STOP_LINK_LOST:
        ack = box[L.LB.stop_ack]
        why += (
            f"; the device acknowledged the emergency stop {ack:.0f} period(s) later"
            if ack >= 0
            else "; the device did not acknowledge the emergency stop"
        )
    return why


class LinkedBench(Bench):
    """A bench behind the hardware link at ``host:port``."""

    kind = "udp"
    knows_truth = False
    mode = P.MODE_HOST  # the host runs the controller step

    def __init__(self, profile: Profile, host: str, port: int, timeout_s: float | None = None):
        self.profile = profile
        self.timeout_s = profile.safety.link_timeout_s if timeout_s is None else timeout_s
        self.peer = (host, port)
        try:
            key = P.key_from_environment()
        except (OSError, ValueError) as exc:
            raise BenchUnavailable(f"the link key: {exc}") from None
        self.shared = P.Link(key)  # the handshake's frames
        self.link = self.shared  # the session's, once it is open
        self.key = _key_array(key)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.session = 0
        self.session_notes: dict = {}
        self._thread: threading.Thread | None = None
        self._job = 0

    # --- reaching the bench ------------------------------------------------------------
    def connect(self, controller: Controller) -> None:
        """Open a session (BenchUnavailable when no device answers), then serve the device
        from the compiled loop, in its safe state until homing starts."""
        if wire.UNSUPPORTED:
            raise BenchUnavailable(f"the hardware link cannot run here: {wire.UNSUPPORTED}")
        self._allocate(controller)
        self._warm()  # load (or compile) the loop now: a second later the device waits
        # locking takes a while (all that is mapped is paged in): before the device waits
        self.session_notes = {"memory": realtime.lock_memory(), "keyed": bool(self.key.size)}
        try:
            self.sock.connect(self.peer)
            self.session = self._handshake()
        except OSError as exc:
            raise BenchUnavailable(self._unavailable(f"({exc.strerror or exc})")) from None
        self.cfg[L.LC.session] = self.session
        # the loop blocks in recv() for at most a quarter of the link timeout at a time
        wait_us = max(1000, int(self.timeout_s * 1e6 / 4))
        self.sock.settimeout(None)
        self.sock.setsockopt(
            socket.SOL_SOCKET, socket.SO_RCVTIMEO, struct.pack("ll", wait_us // 10**6, wait_us)
        )
        granted = threading.Event()

        def serve() -> None:
            self.session_notes["scheduling"] = realtime.realtime_thread(realtime.HOST_PRIORITY)
            granted.set()
            session_loop(self.sock.fileno(), self.key, *self._loop_arrays())

        self._thread = threading.Thread(target=serve, name="link-loop", daemon=True)
        self._thread.start()
        granted.wait()

    def _allocate(self, controller: Controller) -> None:
        """The arrays the loop works on, for the longest job of the session."""
        prof, dt = self.profile, controller.reference.dt
        longest = longest_homing(controller.refs[0], prof, dt)
        cap = max(controller.reference.n, longest)
        s = prof.safety
        self.cfg = np.zeros(L.CFG.size)
        c = L.LC
        self.cfg[c.period_ns] = dt * 1e9
        self.cfg[c.timeout_ns] = self.timeout_s * 1e9
        self.cfg[c.position_min], self.cfg[c.position_max] = s.position_min_m, s.position_max_m
        self.cfg[c.max_pressure], self.cfg[c.max_load] = s.max_pressure_pa, s.max_contact_force_n
        self.cfg[c.max_following] = s.max_following_error_m
        self.cfg[c.max_lost_fraction] = s.max_lost_fraction
        self.cfg[c.arm_frames], self.cfg[c.ack_frames] = ARM_FRAMES, ACK_FRAMES
        self.cfg[c.jump_slack] = JUMP_SLACK
        self.box = np.zeros(L.BOX.size)
        self.box[L.LB.mode] = L.IDLE
        self.rows = np.zeros((cap, REF.size))
        self.rest = controller.refs[0].copy()
        self.record = np.zeros((cap, REC.size))
        clear_truth(self.record)
        self.arrivals = np.zeros(cap, np.int64)
        self.st, self.st_end = controller.st.copy(), controller.st.copy()
        self._controller = controller

    def _loop_arrays(self) -> tuple:
        ctl = self._controller
        return (self.cfg, self.box, self.rows, self.rest, self.record, self.arrivals, self.st,
                self.st_end, ctl.c, ctl.p_nom)  # fmt: skip

    def _warm(self) -> None:
        """Run the loop once on a socket nobody writes to: it loads from the cache (or
        compiles) and returns at its first timeout."""
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as quiet:
            quiet.bind(("127.0.0.1", 0))
            quiet.connect(quiet.getsockname())
            quiet.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, struct.pack("ll", 0, 1000))
            cfg, box = self.cfg.copy(), self.box.copy()
            cfg[L.LC.timeout_ns] = 0.0
            ctl = self._controller
            session_loop(quiet.fileno(), self.key, cfg, box, self.rows[:1], self.rest.copy(),
                         self.record[:1].copy(), self.arrivals[:1].copy(), self.st.copy(),
                         self.st_end.copy(), ctl.c, ctl.p_nom)  # fmt: skip

    def _handshake(self) -> int:
        """Open a session: HELLO, said again every HELLO_EVERY_S, until the CHALLENGE that
        answers it; the HELLO again with its cookie, until the WELCOME. From then on the
        frames of the session are sealed with its own key (``self.link``, ``self.key``)."""
        nonce, cookie = P.new_nonce(), 0
        period_us = round(self.profile.control.sample_period_s * 1e6)
        deadline = time.monotonic() + CONNECT_TIMEOUT_S
        self.sock.settimeout(HELLO_EVERY_S)
        self._busy = self._challenged = False
        while time.monotonic() < deadline:
            self.sock.send(self.shared.pack(P.HELLO, 0, 0, period_us, self.mode, 0, nonce, cookie))
            end = min(deadline, time.monotonic() + HELLO_EVERY_S)
            while time.monotonic() < end:
                try:
                    f = self.shared.unpack(self.sock.recv(512))
                except (TimeoutError, ConnectionRefusedError):
                    break
                except P.FrameError:
                    continue
                if f.kind == P.CHALLENGE and f.payload[3] == nonce:
                    self._challenged = True
                    self._busy = bool(f.payload[0] & P.CH_BUSY)
                    if f.payload[4] and f.payload[4] != cookie:
                        cookie = f.payload[4]
                        break  # answer it at once
                elif f.kind == P.WELCOME and f.payload[3:] == (nonce, cookie) and f.session:
                    self.link = self.shared.for_session(nonce, cookie, f.session)
                    self.key = _key_array(self.link.key)
                    self._check_welcome(f, period_us)
                    return f.session
        raise BenchUnavailable(self._unavailable(f"within {CONNECT_TIMEOUT_S:g} s"))

    def _check_welcome(self, f: P.Frame, period_us: int) -> None:
        why = ""
        if f.payload[0] != period_us:
            why = (f"the device at {self._where()} samples every {f.payload[0]} us, the "
                   f"profile every {period_us} us (control.sample_period_s)")  # fmt: skip
        elif self.mode == P.MODE_DEVICE and not f.payload[1] & P.CAP_EXECUTE:
            why = (f"the device at {self._where()} cannot run the controller step itself: "
                   f"drop '?executes=device' from --plant")  # fmt: skip
        if why:
            self.sock.send(self.link.pack(P.BYE, f.session, 0))
            raise BenchUnavailable(why)

    def _where(self) -> str:
        return f"{self.peer[0]}:{self.peer[1]}"

    def _unavailable(self, detail: str = "") -> str:
        h, p = self.peer
        if getattr(self, "_busy", False):
            return (
                f"the bench at {h}:{p} serves another host {detail}: a device serves one host "
                "at a time; wait for that run to end (or stop it), then try again"
            ).replace("  ", " ")
        if getattr(self, "_challenged", False):
            return (f"the bench at {h}:{p} answered but opened no session {detail}; try "
                    "again").replace("  ", " ")  # fmt: skip
        keyed = (
            "the link is keyed here: a device with another key (or none) does not answer"
            if self.shared.key
            else f"a keyed device needs the key in {P.KEY_FILE_ENV} or {P.KEY_ENV} here too"
        )
        return (
            f"no bench answered at {h}:{p} {detail}: is it running and listening there? "
            f"{keyed} (try 'fatigue-bench emulate PROFILE --listen {h}:{p}')"
        ).replace("  ", " ")

    # --- jobs ----------------------------------------------------------------------
    def _run_job(self, rows: np.ndarray, what: str, record: np.ndarray | None = None) -> int:
        """Post ``rows`` to the loop and wait until it has run them; their sample count.
        Their record goes into ``record``, as far as it was run: a stop raises (after the
        device acknowledged its safe state, or did not)."""
        self._raise_if_stopped("between cycles: ")
        n = len(rows)
        self.rows[:n] = rows
        self._job += 1
        self.box[L.LB.job_n] = n
        self.box[L.LB.mode] = L.REST
        self.box[L.LB.job] = self._job  # last: the loop starts on the next frame
        while self.box[L.LB.done_job] < self._job and not self.box[L.LB.stopped]:
            time.sleep(0.002)
        if record is not None:
            done = n if not self.box[L.LB.stop] else max(int(self.box[L.LB.stop_k]), 0)
            record[:done] = self.record[:done]
        self._raise_if_stopped(what)
        return n

    def _raise_if_stopped(self, where: str) -> None:
        box = self.box
        if not box[L.LB.stop]:
            return
        self._thread.join(timeout=(ACK_FRAMES + 50) * self.cfg[L.LC.period_ns] / 1e9 + 1.0)
        kind = LinkLost if box[L.LB.stop] == L.STOP_LINK_LOST else SafetyStop
        k = int(box[L.LB.stop_k])
        at = f"sample {k}: " if k >= 0 and where != "between cycles: " else ""
        raise kind(
            f"{where}{at}{stop_text(box, self.profile.safety, self._where())}",
            samples=max(k, 0) if at else 0,
        )

    def home(self, controller: Controller) -> dict:
        """Bring the bench from wherever the session finds it to the cycle's start, under
        position control, before the first cycle (:func:`homing_rows`). Nothing of it is
        recorded in a cycle; what it did goes into the manifest."""
        self.st[:] = controller.st
        y0 = self._first_position()
        rows = homing_rows(controller.refs[0], y0, self.profile, controller.reference.dt)
        try:
            self._run_job(rows, "")
        except SafetyStop as stop:
            raise SafetyStop(f"homing to the start position: {stop}") from None
        controller.st[:] = self.st_end
        return {"from_m": y0, "to_m": float(controller.refs[0][R.y_d]),
                "duration_s": len(rows) * controller.reference.dt}  # fmt: skip

    def hold(self, controller: Controller, mode: str, released) -> dict:
        """``fatigue-bench pause``, between two cycles: ``under-control``, the loop goes on
        holding the last row of the cycle, as between any two cycles; ``safe-state``, it
        sends disabling commands (the device waits in its safe state), and homes the
        bench again once released. A stop meanwhile (the link lost, a limit) raises."""
        if mode == "safe-state":
            self.box[L.LB.mode] = L.IDLE
        try:
            while not released():
                self._raise_if_stopped(HOLDING)
                time.sleep(0.05)
        finally:
            self.box[L.LB.mode] = L.REST
        self._raise_if_stopped(HOLDING)
        return {"homing": self.home(controller)} if mode == "safe-state" else {}

    def _first_position(self) -> float:
        """Where the carriage is: the first sensor frame of the session says."""
        deadline = time.monotonic() + CONNECT_TIMEOUT_S
        while not self.box[L.LB.frames] and time.monotonic() < deadline:
            time.sleep(0.002)
        return float(self.box[L.LB.y])

    def run_cycle(self, cycle: int, controller: Controller, record: np.ndarray) -> dict:
        n = self._run_job(controller.refs, f"at cycle {cycle}, ", record)
        controller.st[:] = self.st_end
        box = self.box
        got = self.arrivals[:n]
        both = (got[1:] > 0) & (got[:-1] > 0)
        jitter = np.abs(np.diff(got)[both] - self.cfg[L.LC.period_ns]) / 1e3
        if jitter.size == 0:
            jitter = np.full(1, np.nan)
        return {
            "jitter_p50_us": float(np.percentile(jitter, 50)),
            "jitter_p99_us": float(np.percentile(jitter, 99)),
            "jitter_max_us": float(jitter.max()),
            "lost_frames": float(box[L.LB.lost]),
            "late_commands": float(box[L.LB.late_end] - box[L.LB.late_start]),
            "foreign_frames": float(box[L.LB.foreign]),
            "duplicate_frames": float(box[L.LB.duplicates]),
            "reordered_frames": float(box[L.LB.reordered]),
            "ignored_by_device": float(box[L.LB.ignored_end] - box[L.LB.ignored_start]),
        }

    # --- the end -------------------------------------------------------------------
    def close(self) -> None:
        """Send the device to its safe state (acknowledged, or said until the loop gives
        up), close the session, let go of the link."""
        if self.sock.fileno() < 0:
            return
        if self._thread is not None:
            self.box[L.LB.mode] = L.QUIT
            self._thread.join(timeout=(ACK_FRAMES + 50) * self.cfg[L.LC.period_ns] / 1e9 + 2.0)
        if self.session:
            try:
                for _ in range(3):  # UDP: say it more than once
                    self.sock.send(self.link.pack(P.BYE, self.session, 0))
            except OSError:
                pass
        self.sock.close()
