"""The link's rules frame by frame, without sockets: the protocol, the device, the host's filter.

Every probe a third party or a careless colleague made against the link is here as a
test of the logic that refuses it; tests/test_link.py repeats them against the real
emulator in real time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fatigue_bench.drive.limits import breach
from fatigue_bench.emulator.device import DeviceSession
from fatigue_bench.emulator.server import bind_warning
from fatigue_bench.link import protocol as P
from fatigue_bench.link import wire as W
from fatigue_bench.link.host import device_stop
from fatigue_bench.link.rt_layout import BOX, CFG, LB, LC
from fatigue_bench.link.rt_loop import _advance_window, _classify

HOST, INTRUDER = ("127.0.0.1", 40000), ("127.0.0.1", 40001)
KEY = b"0123456789abcdef-lab-key"


def sensor(k=7):
    return P.Sensor(k, P.ST_ENABLED, 2, 1, 123456, 0.1, 4e5, 3.9e5, 12.5)


@pytest.mark.parametrize("key", [None, KEY], ids=["unkeyed", "keyed"])
def test_frames_round_trip_and_reject_what_is_not_of_this_link(key):
    link = P.Link(key)
    f = link.unpack(link.sensor(99, sensor()))
    assert (f.kind, f.session) == (P.SENSOR, 99) and P.as_sensor(f) == sensor()
    c = P.Command(7, P.FL_ENABLE, -1.25)
    assert P.as_command(link.unpack(link.command(99, c))) == c
    data = link.command(99, c)
    for bad in (data[:-1], b"\x00" * len(data), data[:2] + b"\x01" + data[3:], b""):
        with pytest.raises(P.FrameError):
            link.unpack(bad)
    if key:
        with pytest.raises(P.FrameError, match="MAC"):
            P.Link(b"another key, 16 bytes+").unpack(data)
        tampered = bytearray(data)
        tampered[16] ^= 1  # one bit of the command's value
        with pytest.raises(P.FrameError, match="MAC"):
            link.unpack(bytes(tampered))
        with pytest.raises(P.FrameError):
            P.Link(None).unpack(data)  # an unkeyed end does not take keyed frames


@pytest.mark.parametrize("key", [None, KEY], ids=["unkeyed", "keyed"])
def test_the_compiled_codec_agrees_with_the_protocol_byte_for_byte(key):
    link = P.Link(key)
    k = np.frombuffer(key, np.uint8).copy() if key else np.zeros(0, np.uint8)
    scratch, md_len = np.zeros(64, np.uint8), np.zeros(1, np.uint32)
    data = link.sensor(99, sensor())
    buf = np.zeros(512, np.uint8)
    buf[: len(data)] = np.frombuffer(data, np.uint8)
    sb, cb = W.SENSOR_BODY, W.COMMAND_BODY
    assert W.valid(buf, len(data), P.SENSOR, sb, 99, k, scratch, md_len)
    assert not W.valid(buf, len(data), P.SENSOR, sb, 98, k, scratch, md_len)  # another session
    assert not W.valid(buf, len(data), P.COMMAND, cb, 99, k, scratch, md_len)
    assert not W.valid(buf, len(data) - 1, P.SENSOR, sb, 99, k, scratch, md_len)
    meas, head = np.zeros(4), np.zeros(4, np.int64)
    W.read_sensor(buf, meas, head)
    s = sensor()
    assert head.tolist() == [s.seq, s.status, s.late, s.ignored]
    assert meas.tolist() == [s.y_m, s.p_p_pa, s.p_n_pa, s.load_n]
    if key:
        buf[30] ^= 1
        assert not W.valid(buf, len(data), P.SENSOR, sb, 99, k, scratch, md_len)
    out = np.zeros(128, np.uint8)
    n = W.write_command(out, 99, 7, P.FL_ENABLE, -1.25, k, scratch, md_len)
    assert bytes(out[:n]) == link.command(99, P.Command(7, P.FL_ENABLE, -1.25))


def test_device_status_bits_that_end_a_run():
    assert device_stop(P.ST_ENABLED) == ""
    assert device_stop(0) == ""
    assert "emergency stop" in device_stop(P.ST_ESTOP | P.ST_ENABLED)
    both = device_stop(P.ST_FAULT | P.ST_SUPPLY_LOW)
    assert "fault" in both and "supply pressure low" in both
    assert "watchdog" in device_stop(P.ST_WATCHDOG)


# --- the device ---------------------------------------------------------------------
class Periods:
    """A DeviceSession driven period by period, as the emulator drives it."""

    def __init__(self, key=None, watchdog=20):
        self.shared = P.Link(key)
        self.link = self.shared  # the session's, once one is open
        self.dev = DeviceSession(self.shared, u_max=10.0, period_us=1000,
                                 watchdog_periods=watchdog)  # fmt: skip
        self.k = 0

    def say(self, data, addr=HOST):
        reply = self.dev.receive(data, addr, self.k)
        return None if reply is None else self.shared.unpack(reply)

    def hello(self, addr=HOST, nonce=1, cookie=0):
        """HELLO, and HELLO again with the challenge's cookie: the WELCOME (or the
        challenge when the device opened no session)."""
        f = self.say(self.shared.pack(P.HELLO, 0, 0, 1000, P.MODE_HOST, 0, nonce, cookie), addr)
        if f is not None and f.kind == P.CHALLENGE and f.payload[4]:
            self.hello2 = self.shared.pack(P.HELLO, 0, 0, 1000, P.MODE_HOST, 0, nonce,
                                           f.payload[4])  # fmt: skip
            f = self.say(self.hello2, addr)
        if f is not None and f.kind == P.WELCOME:
            self.link = self.shared.for_session(nonce, f.payload[4], f.session)
        return f

    def period(self, *datagrams):
        """One period: the datagrams ``(addr, bytes)`` arrive, then it ends."""
        for addr, data in datagrams:
            self.dev.receive(data, addr, self.k)
        self.dev.end_period()
        self.k += 1

    def cmd(self, flags, u, seq=None, session=None, addr=HOST):
        s = self.dev.session if session is None else session
        return addr, self.link.command(s, P.Command(self.k if seq is None else seq, flags, u))

    def enable(self, u=2.0, periods=3):
        for _ in range(periods):
            self.period(self.cmd(P.FL_ENABLE, u))


def test_a_session_belongs_to_its_host_and_an_intruder_is_never_followed():
    d = Periods()
    w = d.hello()
    assert w.kind == P.WELCOME and w.session == d.dev.session
    assert w.payload[:2] == (1000, P.CAP_EXECUTE) and w.payload[3] == 1
    d.enable(2.0)
    assert d.dev.u == 2.0 and d.dev.status & P.ST_ENABLED
    # another host: its HELLO is answered "busy", its commands (any seq, the right
    # session id even, guessed or sniffed) are not followed, its stops neither
    busy = d.hello(INTRUDER, nonce=2)
    assert busy.kind == P.CHALLENGE and busy.payload[0] & P.CH_BUSY and busy.payload[4] == 0
    for seq in (d.k, d.k + 1, 0, 2**32 - 1):
        for flags, u in ((P.FL_ENABLE, -4.0), (P.FL_ESTOP, 0.0), (0, 0.0)):
            d.period(d.cmd(flags, u, seq=seq, addr=INTRUDER), d.cmd(P.FL_ENABLE, 2.0))
            assert d.dev.u == 2.0 and d.dev.status & P.ST_ENABLED
    # the session's host with another session id (an old one, a guess): ignored too
    d.period(d.cmd(P.FL_ENABLE, -4.0, session=d.dev.session ^ 1), d.cmd(P.FL_ENABLE, 2.0))
    assert d.dev.u == 2.0
    assert d.dev.counters.refused_hellos == 1 and d.dev.counters.ignored == 1 + 12 + 1


def test_a_replayed_or_duplicated_command_answers_no_sample():
    d = Periods()
    d.hello()
    addr, captured = d.cmd(P.FL_ENABLE, 3.0)
    d.period((addr, captured))
    assert d.dev.u == 3.0
    # replayed in the next periods, alone or before the genuine command
    d.period((addr, captured))
    assert d.dev.late == 1  # the replay did not count as this period's command
    d.period((addr, captured), d.cmd(P.FL_ENABLE, 1.0))
    assert d.dev.u == 1.0 and d.dev.counters.stale == 2
    d.period(d.cmd(P.FL_ENABLE, 1.5), d.cmd(P.FL_ENABLE, 9.0))  # the same sample twice
    assert d.dev.u == 1.5 and d.dev.counters.duplicates == 1
    d.period((INTRUDER, captured))  # from elsewhere: foreign
    assert d.dev.counters.foreign == 1


def test_a_fresh_emergency_stop_is_obeyed_at_once_and_latches_until_a_disable():
    d = Periods()
    d.hello()
    d.enable(4.0)
    d.period()  # its command did not come in time: the stop that answers it comes next
    d.period(d.cmd(P.FL_ESTOP, 0.0, seq=d.k - 1))  # late by a period, still the newest
    assert d.dev.u == 0.0 and d.dev.status & P.ST_ESTOP and not d.dev.status & P.ST_ENABLED
    d.enable(4.0)  # latched: enabling again needs a disable first
    assert d.dev.u == 0.0 and not d.dev.status & P.ST_ENABLED
    d.period(d.cmd(0, 0.0))  # a disable: the safe state, latches reset
    assert not d.dev.status & P.ST_ESTOP
    d.enable(4.0)
    assert d.dev.u == 4.0


@pytest.mark.parametrize("when", ["replayed", "older", "from the future", "sample 0"])
def test_a_stop_or_a_disable_that_is_not_fresh_is_not_obeyed(when):
    """A captured stop or disable, replayed from the host's own address (a keyed link:
    its MAC holds), changes nothing; nor does one that names a sample not yet sent."""
    d = Periods(key=KEY)
    d.hello()
    d.period(d.cmd(0, 0.0))
    captured = {flags: d.cmd(flags, 0.0, seq=d.k - 1) for flags in (P.FL_ESTOP, 0)}
    d.enable(4.0, periods=5)
    for flags in (P.FL_ESTOP, 0):
        seq = {"older": d.k - 3, "from the future": d.k + 1, "sample 0": 0}.get(when)
        frame = captured[flags] if seq is None else d.cmd(flags, 0.0, seq=seq)
        d.period(frame, d.cmd(P.FL_ENABLE, 4.0))
        assert d.dev.u == 4.0 and d.dev.status & P.ST_ENABLED, (when, flags)
    assert d.dev.counters.stale == 2


@pytest.mark.parametrize("u", [math.nan, math.inf, -math.inf, 10.5, -1e300])
def test_a_command_that_is_not_finite_or_out_of_range_sends_the_device_to_its_safe_state(u):
    d = Periods()
    d.hello()
    d.enable(2.0)
    d.period(d.cmd(P.FL_ENABLE, u))
    assert d.dev.u == 0.0 and math.isfinite(d.dev.u)
    assert d.dev.status & P.ST_FAULT and d.dev.status & P.ST_BAD_COMMAND
    d.enable(2.0)
    assert d.dev.u == 0.0  # held until a disable
    d.period(d.cmd(0, 0.0))
    d.enable(2.0)
    assert d.dev.u == 2.0 and not d.dev.status & P.ST_FAULT and d.dev.counters.bad_commands == 1


def test_the_watchdog_and_the_end_of_a_session():
    d = Periods(watchdog=5)
    d.hello()
    d.enable(2.0)
    for _ in range(5):
        d.period()
    assert d.dev.u == 0.0 and d.dev.status & P.ST_WATCHDOG and d.dev.late == 5
    d.period((HOST, d.link.pack(P.BYE, d.dev.session, 0)))
    assert not d.dev.open
    assert d.hello(INTRUDER, nonce=3).kind == P.WELCOME  # a new host, once it is free
    d2 = Periods()
    d2.hello()
    d2.dev.session_timeout = 10
    for _ in range(10):
        d2.period()
    assert not d2.dev.open  # a silent host loses its session


def test_the_same_host_restarted_gets_a_new_session_and_a_lost_welcome_is_said_again():
    d = Periods()
    first = d.hello(nonce=1)
    assert d.say(d.hello2) == first  # the WELCOME was lost: the same one again
    d.enable(2.0)
    second = d.hello(nonce=2)  # the host started again from the same port
    assert second.session != first.session and d.dev.u == 0.0


@pytest.mark.parametrize("key", [None, KEY], ids=["unkeyed", "keyed"])
def test_a_replayed_hello_opens_no_session_and_locks_no_host_out(key):
    """Both HELLOs of a session, captured and replayed from the host's address after the
    session ended, at once and later: each gets a challenge, never a WELCOME, and a
    new host is welcomed between the replays."""
    d = Periods(key=key)
    first = d.say(d.shared.pack(P.HELLO, 0, 0, 1000, P.MODE_HOST, 0, 7, 0))
    hello1 = d.shared.pack(P.HELLO, 0, 0, 1000, P.MODE_HOST, 0, 7, 0)
    assert first.kind == P.CHALLENGE and first.payload[4]
    hello2 = d.shared.pack(P.HELLO, 0, 0, 1000, P.MODE_HOST, 0, 7, first.payload[4])
    assert d.say(hello2).kind == P.WELCOME
    d.period((HOST, d.shared.for_session(7, first.payload[4], d.dev.session).pack(
        P.BYE, d.dev.session, 0)))  # fmt: skip
    assert not d.dev.open
    for wait in (0, 10, 1500, 5000):  # periods after the session ended
        for _ in range(wait):
            d.period()
        for replay in (hello1, hello2):
            got = d.say(replay)
            assert got.kind == P.CHALLENGE and not d.dev.open, wait
        assert d.hello(INTRUDER, nonce=wait + 100).kind == P.WELCOME  # free for a new host
        d.period((INTRUDER, d.link.pack(P.BYE, d.dev.session, 0)))
        assert not d.dev.open


def test_a_cookie_is_the_devices_own_and_ages_out():
    d = Periods(key=KEY)
    ch = d.say(d.shared.pack(P.HELLO, 0, 0, 1000, P.MODE_HOST, 0, 9, 0))
    # another address, another nonce, a guessed cookie: a new challenge, no session
    for addr, nonce, cookie in ((INTRUDER, 9, ch.payload[4]), (HOST, 10, ch.payload[4]),
                                (HOST, 9, ch.payload[4] ^ 1)):  # fmt: skip
        got = d.say(d.shared.pack(P.HELLO, 0, 0, 1000, P.MODE_HOST, 0, nonce, cookie), addr)
        assert got.kind == P.CHALLENGE and not d.dev.open
    for _ in range(2000):  # two epochs later
        d.period()
    got = d.say(d.shared.pack(P.HELLO, 0, 0, 1000, P.MODE_HOST, 0, 9, ch.payload[4]))
    assert got.kind == P.CHALLENGE and got.payload[4] != ch.payload[4] and not d.dev.open


def test_a_keyed_device_follows_only_frames_with_the_key():
    d = Periods(key=KEY)
    d.hello()
    d.enable(2.0)
    forged = P.Link(b"not the lab's key!!").command(d.dev.session, P.Command(d.k, 1, -4.0))
    d.period((HOST, forged), d.cmd(P.FL_ENABLE, 2.0))
    assert d.dev.u == 2.0 and d.dev.counters.foreign == 1
    unkeyed = P.Link(None).command(d.dev.session, P.Command(d.k, P.FL_ESTOP, 0.0))
    d.period((HOST, unkeyed), d.cmd(P.FL_ENABLE, 2.0))
    assert d.dev.u == 2.0 and d.dev.counters.foreign == 2
    # the shared key itself does not seal frames of a session: the session's key does
    shared = d.shared.command(d.dev.session, P.Command(d.k, P.FL_ESTOP, 0.0))
    d.period((HOST, shared), d.cmd(P.FL_ENABLE, 2.0))
    assert d.dev.u == 2.0 and d.dev.counters.foreign == 3


# --- the host's filter ----------------------------------------------------------------
def _host_view():
    cfg, box = np.zeros(CFG.size), np.zeros(BOX.size)
    cfg[LC.period_ns], cfg[LC.jump_slack] = 1e6, 10
    return cfg, box, np.zeros(100, np.uint8)


def test_the_host_counts_duplicates_and_reordered_frames_and_answers_neither():
    cfg, box, win = _host_view()
    t, expected = 0, -1
    for seq in (100, 101, 103):  # 102 is late
        gap = _classify(seq, expected, t, t - 1e6, win, cfg, box, True, 100)
        assert gap >= 0
        _advance_window(win, expected, seq)
        expected = seq + 1
    assert win.sum() == 1  # 102 missing
    box[LB.lost] = 1
    assert _classify(102, expected, t, t, win, cfg, box, True, 100) == -1
    assert box[LB.reordered] == 1 and box[LB.lost] == 0 and win.sum() == 0
    assert _classify(101, expected, t, t, win, cfg, box, True, 100) == -1
    assert _classify(102, expected, t, t, win, cfg, box, True, 100) == -1
    assert box[LB.duplicates] == 2


def test_the_host_takes_no_frame_that_runs_further_ahead_than_the_clock_allows():
    cfg, box, win = _host_view()
    # 5 ms after the last frame: 5 periods and the slack may have passed, not 10^6
    assert _classify(1_000_000, 10, 5e6, 0.0, win, cfg, box, True, 0) == -1
    assert box[LB.foreign] == 1
    assert _classify(14, 10, 5e6, 0.0, win, cfg, box, True, 0) == 4


def test_the_safety_limits_on_the_sensed_signals():
    cfg = np.array([-0.245, 0.245, 7.5e5, 1500.0, 0.06])  # drive/limits.py's LIMITS order
    ok = np.array([0.0, 4e5, 4e5, 100.0])
    assert breach(cfg, ok, 0.0, True) == (0, 0.0)
    for meas, code in (
        ([0.3, 4e5, 4e5, 0.0], 1),
        ([math.nan, 4e5, 4e5, 0.0], 1),
        ([0.0, 8e5, 4e5, 0.0], 2),
        ([0.0, 4e5, math.nan, 0.0], 2),
        ([0.0, 4e5, 4e5, 1600.0], 3),
        ([0.1, 4e5, 4e5, 0.0], 4),
    ):
        assert breach(cfg, np.array(meas), 0.0, True)[0] == code
    assert breach(cfg, np.array([0.1, 4e5, 4e5, 0.0]), 0.0, False) == (0, 0.0)


# --- where a device may serve ---------------------------------------------------------
def test_serving_beyond_loopback_needs_an_opt_in_and_a_key():
    assert bind_warning("127.0.0.1", False, False, False) == ""
    assert bind_warning("localhost", False, False, False) == ""
    with pytest.raises(ValueError, match="--allow-remote"):
        bind_warning("0.0.0.0", False, True, False)
    with pytest.raises(ValueError, match="key"):
        bind_warning("192.168.1.20", True, False, False)
    assert "without a key" in bind_warning("0.0.0.0", True, False, True)
    assert "shared key" in bind_warning("0.0.0.0", True, True, False)


def test_the_key_comes_from_a_file_or_the_environment(tmp_path, monkeypatch):
    monkeypatch.delenv(P.KEY_ENV, raising=False)
    monkeypatch.delenv(P.KEY_FILE_ENV, raising=False)
    assert P.key_from_environment() is None
    monkeypatch.setenv(P.KEY_ENV, "short")
    with pytest.raises(ValueError, match="16 bytes"):
        P.key_from_environment()
    f = tmp_path / "link.key"
    f.write_text(KEY.decode() + "\n")
    monkeypatch.setenv(P.KEY_FILE_ENV, str(f))
    assert P.key_from_environment() == KEY  # the file wins, without its line break
