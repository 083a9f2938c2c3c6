"""Obligations of the wire and the handshake (docs/hardware-link.md, "Frames", "Sessions")."""

from __future__ import annotations

import os
import struct
import time

from ..link import protocol as P
from .client import Client, Target
from .registry import held, obligation


def _session(t: Target, mode: int = P.MODE_HOST) -> Client:
    c = Client(t)
    if not c.open(mode):
        c.close()
        raise AssertionError("the device did not open a session through the challenge")
    return c


def _refused(c: Client, f: P.Frame | None, nonce: int, cookie: int) -> bool:
    """Whether ``f`` answers with a fresh challenge (neither a session nor "busy"); a
    session a broken device opened anyway is closed again, so that the next probe finds
    the device free."""
    if f is not None and f.kind == P.WELCOME:
        link = c.shared.for_session(nonce, cookie, f.session)
        c.send(link.pack(P.BYE, f.session, 0))
        return False
    return f is not None and f.kind == P.CHALLENGE and not f.payload[0] & P.CH_BUSY


@obligation("W1", "wire", "a HELLO is answered with a CHALLENGE: the nonce, a new cookie, "
            "the device's period")  # fmt: skip
def hello_challenge(t: Target):
    c = Client(t)
    nonce = P.new_nonce()
    f = c.ask(nonce)
    c.close()
    if f is None:
        return held(False, "no answer in 1 s")
    ok = f.kind == P.CHALLENGE and f.payload[3] == nonce and f.payload[4] != 0
    return held(
        ok and f.payload[1] == t.period_us,
        f"period {f.payload[1]} us, cookie {'given' if f.payload[4] else 'missing'}",
    )


@obligation("W2", "wire", "datagrams that are not frames (short, foreign magic, version, "
            "kind or size) are ignored and counted")  # fmt: skip
def junk_counted(t: Target):
    c = _session(t)
    before = c.latest()
    head = struct.pack("<HBBII", P.MAGIC, P.VERSION, P.COMMAND, c.session, before.seq)
    junk = [os.urandom(7), b"XX" + head[2:] + bytes(28), head[:2] + b"\x09" + head[3:] + bytes(28),
            head[:3] + b"\x0d" + head[4:] + bytes(28), head + bytes(5)]  # fmt: skip
    for j in junk:
        c.send(j)
    time.sleep(0.03)
    after = c.latest()
    c.close()
    counted = after.ignored - before.ignored if after else 0
    return held(
        after is not None and counted >= len(junk),
        f"{counted} of {len(junk)} counted, session still served",
    )


@obligation("W3", "wire", "a HELLO whose MAC does not hold is not answered", keyed_only=True)
def bad_mac_hello(t: Target):
    c = Client(t)
    frame = bytearray(c.hello_frame(P.new_nonce(), 0))
    frame[-1] ^= 1
    c.send(bytes(frame))
    got = c.frame((P.CHALLENGE, P.WELCOME), 0.3)
    c.close()
    return held(got is None, "no answer" if got is None else "answered")


@obligation("W4", "wire", "a session's frames hold only under the session key: a command "
            "sealed with the shared key is ignored", keyed_only=True)  # fmt: skip
def shared_key_in_session(t: Target):
    c = _session(t)
    wrong = P.Link(t.key)
    before, enabled = c.latest(), False
    for _ in range(30):
        s = c.latest()
        enabled |= bool(s.status & P.ST_ENABLED)
        c.send(wrong.command(c.session, P.Command(s.seq, P.FL_ENABLE, 0.0)))
    after = c.latest()
    c.close()
    return held(
        not enabled and after.ignored - before.ignored >= 25,
        f"{after.ignored - before.ignored} ignored of 30, never enabled",
    )


@obligation("H1", "handshake", "a HELLO with its cookie opens a session: WELCOME with the "
            "nonce, the cookie, a session id and the period, from the safe state")  # fmt: skip
def opens(t: Target):
    c = Client(t)
    ok = c.open()
    first = c.sensor() if ok else None
    w = c.welcome
    c.close()
    if not ok:
        return held(False, "no WELCOME")
    good = w.session != 0 and w.payload[0] == t.period_us and w.payload[3:] == (c.nonce, c.cookie)
    safe = first is not None and not first.status & P.ST_ENABLED
    return held(good and safe, f"session {w.session:#010x}, first frame "
                f"{'in the safe state' if safe else 'ENABLED'}")  # fmt: skip


@obligation("H2", "handshake", "a HELLO replayed after its session ended opens nothing: it "
            "gets a new CHALLENGE")  # fmt: skip
def replayed_hello(t: Target):
    c = _session(t)
    captured = c.hello_frame(c.nonce, c.cookie)
    c.bye()
    time.sleep(0.02)
    c.send(captured)
    got = c.frame((P.CHALLENGE, P.WELCOME), 0.5)
    ok = _refused(c, got[0] if got else None, c.nonce, c.cookie)
    c.session = 0
    c.close()
    kind = {None: "nothing", P.CHALLENGE: "a CHALLENGE", P.WELCOME: "a WELCOME"}
    return held(ok, kind[got[0].kind if got else None])


@obligation("H3", "handshake", "a guessed cookie gets a CHALLENGE, never a session")
def guessed_cookie(t: Target):
    c = Client(t)
    nonce, guess = P.new_nonce(), int.from_bytes(os.urandom(8), "little") | 1
    f = c.ask(nonce, guess)
    ok = _refused(c, f, nonce, guess)
    c.close()
    return held(ok, "a CHALLENGE" if ok else "opened" if f and f.kind == P.WELCOME else "busy")


@obligation("H4", "handshake", "a cookie opens a session only from the address it was given to")
def cookie_bound_to_address(t: Target):
    a, b = Client(t), Client(t)
    nonce = P.new_nonce()
    f = a.ask(nonce)
    g = b.ask(nonce, f.payload[4]) if f is not None else None
    ok = f is not None and _refused(b, g, nonce, f.payload[4])
    a.close()
    b.close()
    return held(ok, "another address got a CHALLENGE" if ok else "another address opened one")


@obligation("H5", "handshake", "a cookie expires: one older than two epochs (2 s) opens nothing")
def cookie_expires(t: Target):
    c = Client(t)
    nonce = P.new_nonce()
    f = c.ask(nonce)
    time.sleep(2.1)
    g = c.ask(nonce, f.payload[4]) if f is not None else None
    ok = f is not None and _refused(c, g, nonce, f.payload[4])
    c.close()
    return held(ok, "refused after 2.1 s" if ok else "opened after 2.1 s")


@obligation("H6", "handshake", "while a session lives, another host's HELLO gets a busy "
            "CHALLENGE (no cookie) and is counted")  # fmt: skip
def busy(t: Target):
    a, b = _session(t), Client(t)
    before = a.latest()
    f = b.ask(P.new_nonce())
    time.sleep(0.01)  # a few periods: the count shows in the frames that follow
    after = a.latest()
    a.close()
    b.close()
    ok = f is not None and f.payload[0] & P.CH_BUSY and f.payload[4] == 0
    return held(
        bool(ok) and after.ignored > before.ignored,
        f"busy {'said' if ok else 'not said'}, counted {after.ignored - before.ignored}",
    )


@obligation("H7", "handshake", "its own host's HELLO said again gets the same WELCOME (the first "
            "was lost)")  # fmt: skip
def welcome_again(t: Target):
    c = _session(t)
    f = c.ask(c.nonce, c.cookie)
    c.close()
    ok = f is not None and f.kind == P.WELCOME and f.session == c.session
    return held(ok, "the same session" if ok else "not the same WELCOME")


@obligation("H8", "handshake", "the same host with a new nonce opens a new session, in the "
            "safe state")  # fmt: skip
def new_nonce_new_session(t: Target):
    c = _session(t)
    enabled = c.enable(0.0)
    old = c.session
    again = c.open()
    first = c.sensor() if again else None
    c.close()
    ok = bool(enabled) and again and c.session != old and not first.status & P.ST_ENABLED
    return held(
        ok,
        f"{old:#010x} -> {c.session:#010x}, first frame "
        f"{'safe' if first is not None and not first.status & P.ST_ENABLED else 'enabled'}",
    )
