"""The run's side of a device-executed session's supervision.

The heartbeat, the receiving of telemetry and the resends run in compiled code
(:func:`~fatigue_bench.link.sup_loop.supervise`) in a thread of their own, at real-time
priority where the system grants it: the host's side of a device session does not wait
for the interpreter to be scheduled. :class:`Supervisor` starts that thread and reads
and writes its mailbox for the run: the telemetry in order, the device's answers to a
job's commit, the counts, and the emergency stop.
"""

from __future__ import annotations

import socket
import struct
import threading
import time

import numpy as np

from . import protocol as P
from . import realtime
from .job import SAMPLE
from .rt_layout import SB, SC, SUP_BOX, SUP_CFG
from .sup_loop import SAMPLES_AT, SLOTS, new_slots, supervise

T = P.TELEMETRY_SAMPLES
#: how often the heartbeat goes out (the device's heartbeat timeout is 10 times longer)
BEAT_S = 0.01
#: a missing telemetry frame is asked for again after this long
ASK_AGAIN_S = 0.03
#: the run must look in at least this often, or the loop stops the bench by itself
PET_TIMEOUT_S = 20.0
#: JOB_DATA frames sent at once (about 40 kB)
BURST = 32
COUNTS = ("lost", "foreign", "duplicates", "reordered")


class Supervisor:
    def __init__(self, sock: socket.socket, link: P.Link, session: int, timeout_s: float):
        self.sock, self.link, self.session = sock, link, session
        self.key = np.frombuffer(link.key, np.uint8).copy() if link.key else np.zeros(0, np.uint8)
        self.cfg = np.zeros(SUP_CFG.size)
        self.cfg[SC.session], self.cfg[SC.timeout_ns] = session, timeout_s * 1e9
        self.cfg[SC.beat_ns], self.cfg[SC.ask_again_ns] = BEAT_S * 1e9, ASK_AGAIN_S * 1e9
        self.cfg[SC.pet_timeout_ns] = PET_TIMEOUT_S * 1e9
        self.box = np.zeros(SUP_BOX.size)
        self.box[SB.ack_k] = -1.0
        self.slots, self.slot_k0, self.asked = new_slots()
        self._pushed: np.ndarray | None = None
        self._counted = dict.fromkeys(COUNTS, 0.0)
        self.scheduling = ""
        self._thread: threading.Thread | None = None

    # --- the thread --------------------------------------------------------------------
    @staticmethod
    def warm(key_size: int) -> None:
        """Load the compiled loop now (or compile it), not once the device sends: it runs
        once on a socket nobody writes to, told to quit."""
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as quiet:
            quiet.bind(("127.0.0.1", 0))
            quiet.connect(quiet.getsockname())
            quiet.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, struct.pack("ll", 0, 1000))
            box = np.zeros(SUP_BOX.size)
            box[SB.quit] = 1.0
            slots, slot_k0, asked = (a[:1] for a in new_slots())
            supervise(quiet.fileno(), np.zeros(key_size, np.uint8), np.zeros(SUP_CFG.size),
                      box, slots, slot_k0, asked)  # fmt: skip

    def start(self) -> None:
        """Start the compiled loop in its own thread (at real-time priority if granted)."""
        self.sock.settimeout(None)  # blocking: the loop's recv waits SO_RCVTIMEO at most
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, struct.pack("ll", 0, 1000))
        self.pet()
        granted = threading.Event()

        def serve() -> None:
            self.scheduling = realtime.realtime_thread(realtime.HOST_PRIORITY)
            granted.set()
            supervise(self.sock.fileno(), self.key, self.cfg, self.box, self.slots,
                      self.slot_k0, self.asked)  # fmt: skip

        self._thread = threading.Thread(target=serve, name="link-supervisor", daemon=True)
        self._thread.start()
        granted.wait()

    def quit(self, timeout_s: float = 2.0) -> None:
        self.box[SB.quit] = 1.0
        if self._thread is not None:
            self._thread.join(timeout=timeout_s)
            self._thread = None

    def pet(self) -> None:
        """The run is alive: the loop goes on heartbeating."""
        self.box[SB.pet_ns] = time.monotonic_ns()

    # --- what the loop reports ---------------------------------------------------------
    @property
    def late(self) -> int:
        return int(self.box[SB.late])

    @property
    def ignored(self) -> int:
        return int(self.box[SB.ignored])

    @property
    def status(self) -> int:
        return int(self.box[SB.status])

    @property
    def top(self) -> int:
        return int(self.box[SB.top])

    @property
    def lost_for_ms(self) -> float:
        """How long the device has been silent (0: it is not), or 1 when a frame it no
        longer keeps is missing, or the run fell further behind than the loop holds."""
        box = self.box
        if box[SB.lost_ms]:
            return float(box[SB.lost_ms])
        return 1.0 if box[SB.forgotten] or box[SB.overflow] else 0.0

    def lost_why(self) -> str:
        if self.box[SB.overflow]:
            return f"the run fell more than {SLOTS * T} samples behind the telemetry"
        if self.box[SB.forgotten]:
            return "a telemetry frame the device no longer keeps never came"
        return ""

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
            self.pet()
            time.sleep(1e-3)

    def take(self) -> np.ndarray | None:
        """The samples received in order since the last take (None: none yet)."""
        self.pet()
        out = [] if self._pushed is None else [self._pushed]
        self._pushed = None
        cursor = int(self.box[SB.cursor])
        while self.slot_k0[slot := (cursor // T) % SLOTS] == cursor:
            data = self.slots[slot]
            count = min(int(data[12:16].view(np.uint32)[0]), T)
            out.append(np.frombuffer(data.tobytes(), SAMPLE, count, SAMPLES_AT).copy())
            cursor += T
            self.box[SB.cursor] = cursor  # first: a copy of the frame now is a duplicate
            self.slot_k0[slot] = -1
        return np.concatenate(out) if out else None

    def push_back(self, samples: np.ndarray) -> None:
        """Samples taken but not used: the next take starts with them."""
        self._pushed = samples if samples.size else None

    def first_position(self, timeout_s: float) -> float | None:
        deadline = time.monotonic() + timeout_s
        while not self.box[SB.has_y0] and time.monotonic() < deadline and not self.lost_for_ms:
            self.pet()
            time.sleep(0.005)
        return float(self.box[SB.y0]) if self.box[SB.has_y0] else None

    def run(self, job_id: int) -> None:
        """The heartbeat names ``job_id`` from now on (said at once)."""
        self.box[SB.run_id] = job_id
        self.box[SB.beat_now] = 1.0

    def wait_ready(self, job_id: int, commit: bytes, timeout_s: float) -> tuple | None:
        """Commit ``job_id`` (said again every 50 ms); the device's answer, or None."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.send(commit)
            until = min(deadline, time.monotonic() + 0.05)
            while time.monotonic() < until:
                self.pet()
                if self.box[SB.ready_job] == job_id:
                    self.box[SB.ready_job] = 0.0
                    return int(self.box[SB.ready_state]), int(self.box[SB.ready_detail])
                time.sleep(0.001)
        return None

    def emergency_stop(self, timeout_s: float) -> float:
        """Say the emergency stop until the device's telemetry shows it in its safe state;
        the periods from the newest sample known when it was said to that one (an upper
        bound: the telemetry comes in frames), or -1."""
        box = self.box
        if not box[SB.stopping]:
            box[SB.stop_from] = box[SB.top]
            box[SB.stopping] = 1.0
        box[SB.beat_now] = 1.0
        deadline = time.monotonic() + timeout_s + 2 * T * 1e-3
        while box[SB.ack_k] < 0 and time.monotonic() < deadline and not box[SB.lost_ms]:
            self.pet()
            time.sleep(0.002)
        ack = box[SB.ack_k]
        return float(max(ack - box[SB.stop_from], 0)) if ack >= 0 else -1.0

    def take_counts(self) -> dict:
        """The counts since the last call."""
        out = {}
        for name in COUNTS:
            now = float(self.box[getattr(SB, name)])
            out[name], self._counted[name] = now - self._counted[name], now
        return out
