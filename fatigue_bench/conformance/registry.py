"""The obligations, registered by family, and what a probe of one returns."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .client import Target


@dataclass(frozen=True)
class Outcome:
    held: bool
    figure: str


@dataclass(frozen=True)
class Obligation:
    id: str
    family: str
    text: str
    probe: Callable[[Target], Outcome]
    keyed_only: bool = False


#: every obligation, in the order the suite runs them
OBLIGATIONS: list[Obligation] = []
FAMILIES = {
    "wire": "frames, sizes and the MAC",
    "handshake": "the challenge, cookies and who opens a session",
    "session": "one host, its frames, the end of a session",
    "commands": "host-executed: freshness, range, stops, latches, the watchdog",
    "jobs": "device-executed: jobs, heartbeats, limits, telemetry",
}


def obligation(id: str, family: str, text: str, keyed_only: bool = False):
    """Register the decorated probe as obligation ``id``."""
    assert family in FAMILIES

    def register(fn: Callable[[Target], Outcome]) -> Callable[[Target], Outcome]:
        OBLIGATIONS.append(Obligation(id, family, text, fn, keyed_only))
        return fn

    return register


def held(ok: bool, figure: str) -> Outcome:
    return Outcome(bool(ok), figure)
