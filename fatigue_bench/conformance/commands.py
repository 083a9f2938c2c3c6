"""Obligations of a session and of host-executed commands (docs/hardware-link.md,
"Sessions", "What the device obeys", "The safe state")."""

from __future__ import annotations

import statistics
import time

import numpy as np

from ..link import protocol as P
from .client import LATCHED, Client, Target
from .registry import held, obligation
from .wire import _session

BAD = P.ST_FAULT | P.ST_BAD_COMMAND


def _free_after(t: Target, keep) -> float:
    """Seconds until another host is no longer told busy (``keep()`` called meanwhile)."""
    b, t0 = Client(t), time.monotonic()
    try:
        while time.monotonic() - t0 < 5.0:
            keep()
            f = b.ask(P.new_nonce(), timeout=0.05)
            if f is not None and not f.payload[0] & P.CH_BUSY:
                return time.monotonic() - t0
            time.sleep(0.02)
        return float("inf")
    finally:
        b.close()


@obligation("S1", "session", "sensor frames come every period, numbered in order")
def sensor_stream(t: Target):
    c = _session(t)
    frames = [c.sensor() for _ in range(300)]
    c.close()
    frames = [f for f in frames if f is not None]
    seqs = np.array([f.seq for f in frames])
    steps = np.diff(seqs)
    period = statistics.median(np.diff([f.t_us for f in frames]) / np.maximum(steps, 1))
    ok = (
        len(frames) == 300
        and (steps >= 1).all()
        and abs(period - t.period_us) <= 0.05 * t.period_us
    )
    return held(ok, f"{len(frames)} frames, {int((steps > 1).sum())} gaps, median period "
                f"{period:.0f} us")  # fmt: skip


@obligation("S2", "session", "a stranger's commands with the session's id never enable the "
            "device; they are counted")  # fmt: skip
def stranger_commands(t: Target):
    a, b = _session(t), Client(t)
    before, enabled = a.latest(), False
    for _ in range(40):
        s = a.latest()
        enabled |= bool(s.status & P.ST_ENABLED)
        b.link = a.link  # even holding the session's key: another address
        b.command(s.seq, P.FL_ENABLE, 0.0, session=a.session)
    after = a.latest()
    a.close()
    b.close()
    return held(
        not enabled and after.ignored - before.ignored >= 35,
        f"{after.ignored - before.ignored} of 40 counted, never enabled",
    )


@obligation("S3", "session", "BYE ends the session: the frames stop, another host may open one")
def bye_ends(t: Target):
    a = _session(t)
    a.latest()
    a.bye()
    time.sleep(0.02)
    a.drain()
    late = a.sensor(0.2)
    b = Client(t)
    opened = b.open()
    a.sock.close()
    b.close()
    return held(late is None and opened, f"frames after BYE: {'some' if late else 'none'}, "
                f"another host {'opened' if opened else 'refused'}")  # fmt: skip


@obligation("S4", "session", "a silent host's session ends within 1000 periods")
def silent_host(t: Target):
    a = _session(t)
    a.latest()
    free = _free_after(t, a.drain)
    a.sock.close()
    limit = 1000 * t.period_us * 1e-6 + 0.5
    return held(free <= limit, f"free after {free:.2f} s (at most {limit:.2f} s)")


@obligation("S5", "session", "replayed frames do not keep a gone host's session open")
def replays_do_not_hold(t: Target):
    a = _session(t)
    s = a.enable(0.0)
    captured = [a.command(s.seq, P.FL_ENABLE, 0.0)] if s else []
    free = _free_after(t, lambda: ([a.send(x) for x in captured], a.drain()))
    a.sock.close()
    limit = 1000 * t.period_us * 1e-6 + 0.5
    return held(bool(captured) and free <= limit, f"free after {free:.2f} s under replays")


@obligation("C1", "commands", "an enabling command for the present sample enables the device")
def enables(t: Target):
    c = _session(t)
    t0 = c.latest().seq
    s = c.enable(0.0)
    c.close()
    return held(s is not None, f"enabled {s.seq - t0} periods after the first frame" if s
                else "never enabled")  # fmt: skip


def _counted(t: Target, bad_seq) -> tuple[bool, int, bool]:
    """An enabled session sent one command of ``bad_seq(newest seq)``; (counted, how
    many, still enabled)."""
    c = _session(t)
    c.enable(0.0)
    c.answer(P.FL_ENABLE, 0.0, 5)
    before = c.latest()
    c.command(bad_seq(before.seq), P.FL_ENABLE, 0.0)
    c.command(before.seq, P.FL_ENABLE, 0.0)
    after = c.answer(P.FL_ENABLE, 0.0, 10)[-1]
    c.close()
    return after.ignored > before.ignored, after.ignored - before.ignored, bool(after.status & 1)


@obligation("C2", "commands", "a command for an older sample counts for nothing, and is counted")
def older_command(t: Target):
    ok, n, _ = _counted(t, lambda k: k - 5)
    return held(ok, f"counted {n}")


@obligation("C3", "commands", "a command for a sample not yet sent is ignored, and counted")
def future_command(t: Target):
    ok, n, _ = _counted(t, lambda k: k + 50)
    return held(ok, f"counted {n}")


@obligation("C4", "commands", "a command captured and sent again is never obeyed")
def replayed_command(t: Target):
    c = _session(t)
    c.enable(0.0)
    s = c.latest()
    captured = c.command(s.seq, P.FL_ENABLE | P.FL_ESTOP, 0.0)  # a stop, then replayed
    for _ in range(50):  # until it is acknowledged
        f = c.sensor()
        if f is None or f.status & P.ST_ESTOP:
            break
    c.enable(0.0)  # a disable resets the latch; enabled again
    before = c.answer(P.FL_ENABLE, 0.0, 3)[-1]
    for _ in range(5):
        c.send(captured)
    after = c.answer(P.FL_ENABLE, 0.0, 10)
    c.close()
    stopped = any(f.status & P.ST_ESTOP for f in after)
    return held(not stopped and after[-1].ignored - before.ignored >= 5,
                f"replayed stop {'obeyed' if stopped else 'ignored'}, counted "
                f"{after[-1].ignored - before.ignored} of 5")  # fmt: skip


def _bad_command(t: Target, u: float) -> tuple[bool, str]:
    """Answer the newest frame with ``u`` until the device reports it (a command that
    came too late for its sample counts for nothing, bad or not)."""
    c = _session(t)
    c.enable(0.0)
    hit, sent = None, None
    for _ in range(30):
        s = c.latest()
        if s is None:
            break
        if s.status & BAD == BAD:
            hit = s
            break
        if not s.status & P.ST_ENABLED:
            c.enable(0.0)
            continue
        sent = s
        c.command(s.seq, P.FL_ENABLE, u)
    c.close()
    ok = hit is not None and not hit.status & P.ST_ENABLED
    return ok, f"fault and bad-command bits {hit.seq - sent.seq} periods after it" if ok else (
        "obeyed"
    )


@obligation("C5", "commands", "a command beyond u_max sends the device to its safe state with "
            "the fault and bad-command bits")  # fmt: skip
def beyond_range(t: Target):
    return held(*_bad_command(t, 1.05 * t.u_max))


@obligation("C6", "commands", "a command that is not a finite number does the same")
def not_finite(t: Target):
    ok1, fig = _bad_command(t, float("nan"))
    ok2, _ = _bad_command(t, float("inf"))
    return held(ok1 and ok2, f"NaN: {fig}; inf: {'the same' if ok2 else 'obeyed'}")


@obligation("C7", "commands", "an emergency stop is acknowledged within 3 periods")
def estop_ack(t: Target):
    c = _session(t)
    c.enable(0.0)
    frames = c.answer(P.FL_ENABLE | P.FL_ESTOP, 0.0, 20)
    c.close()
    ack = next((f for f in frames if f.status & P.ST_ESTOP and not f.status & P.ST_ENABLED), None)
    # counted from the frame the first stop answered (the newest the host had then): a host
    # that stalls before it sends is not the device's delay
    n = ack.seq - frames[0].seq if ack else None
    return held(n is not None and n <= 3, f"acknowledged in {n} periods" if ack else "never")


@obligation("C8", "commands", "a stop that comes a period late is still obeyed")
def late_stop(t: Target):
    c = _session(t)
    c.enable(0.0)
    s = c.latest()  # not answered
    c.sensor()  # the next one came: s is now a period old
    c.command(s.seq, P.FL_ESTOP, 0.0)
    frames = [c.sensor() for _ in range(5)]
    c.close()
    ok = any(f and f.status & P.ST_ESTOP for f in frames)
    return held(ok, "obeyed" if ok else "ignored")


@obligation("C9", "commands", "the emergency stop latches: enabling commands do not enable "
            "until a disable")  # fmt: skip
def estop_latches(t: Target):
    c = _session(t)
    c.enable(0.0)
    c.answer(P.FL_ESTOP, 0.0, 3)
    frames = c.answer(P.FL_ENABLE, 0.0, 30)
    c.close()
    enabled = any(f.status & P.ST_ENABLED for f in frames[2:])
    return held(
        not enabled and frames[-1].status & P.ST_ESTOP,
        "held in its safe state" if not enabled else "enabled again without a disable",
    )


@obligation("C10", "commands", "a disable resets the latches; then the device may enable again")
def disable_resets(t: Target):
    c = _session(t)
    c.enable(0.0)
    c.answer(P.FL_ESTOP, 0.0, 3)
    c.answer(0, 0.0, 3)
    frames = c.answer(P.FL_ENABLE, 0.0, 30)
    c.close()
    last = frames[-1]
    return held(
        last.status & P.ST_ENABLED and not last.status & LATCHED,
        f"status {last.status:#x} after the disable",
    )


@obligation("C11", "commands", "no command for watchdog_periods: the safe state and the "
            "watchdog bit")  # fmt: skip
def watchdog(t: Target):
    c = _session(t)
    s = c.enable(0.0)
    last = c.answer(P.FL_ENABLE, 0.0, 3)[-1].seq  # the last sample answered
    trip = None
    for _ in range(t.watchdog_periods + 200):
        f = c.sensor()
        if f is None or f.status & P.ST_WATCHDOG:
            trip = f
            break
    c.close()
    if s is None or trip is None:
        return held(False, "never tripped")
    # the last command sent may have come too late for its sample (then the device took an
    # earlier one): a few periods either way
    n = trip.seq - last
    ok = abs(n - t.watchdog_periods) <= 3 and not trip.status & P.ST_ENABLED
    return held(ok, f"tripped {n} periods after the last command (configured "
                f"{t.watchdog_periods})")  # fmt: skip


@obligation("C12", "commands", "a period without its command counts as late")
def late_counted(t: Target):
    c = _session(t)
    c.enable(0.0)
    before = c.latest()
    for _ in range(5):
        c.sensor()
    after = c.answer(P.FL_ENABLE, 0.0, 3)[-1]
    c.close()
    return held(after.late - before.late >= 5, f"{after.late - before.late} late over 5 periods")


@obligation("S6", "session", "frames of a session that ended count for nothing in the next one")
def old_session_frames(t: Target):
    c = _session(t)
    s = c.enable(0.0)
    # sealed in this session, never sent in it: on a loaded host the device would have
    # obeyed them here already (its frames of those samples out before they were built)
    old = [c.sealed(s.seq + i, P.FL_ENABLE | P.FL_ESTOP, 0.0) for i in range(1, 4)] if s else []
    c.bye()
    time.sleep(0.02)
    if not c.open():
        c.close()
        return held(False, "no second session")
    before = c.latest()
    for data in old:
        c.send(data)
    frames = [c.sensor() for _ in range(10)]
    c.close()
    stopped = any(f and f.status & P.ST_ESTOP for f in frames)
    counted = frames[-1].ignored - before.ignored if frames[-1] else 0
    return held(
        bool(old) and not stopped and counted >= len(old),
        f"{counted} of {len(old)} counted, {'obeyed' if stopped else 'none obeyed'}",
    )
