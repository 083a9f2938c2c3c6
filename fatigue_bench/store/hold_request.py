"""A run's hold requests: ``fatigue-bench pause`` and ``continue`` speak to the runner
through :data:`HOLD_FILE` in the run folder, and read the holds back from its manifest.

``pause`` writes the file; the runner, between two cycles, holds the bench while it
exists (:mod:`fatigue_bench.campaign.hold`); ``continue`` removes it. The holds are
recorded with their session in the manifest.
"""

from __future__ import annotations

import getpass
import json
import os
import socket
from pathlib import Path

from .files import write_json_atomic
from .record import Manifest
from .rundir import utc_now

HOLD_FILE = "hold.json"


def asked(folder: Path) -> bool:
    return (folder / HOLD_FILE).exists()


def ask(folder: Path) -> None:
    """Ask the run writing ``folder`` to hold at the end of its cycle."""
    who = f"{getpass.getuser()}@{socket.gethostname()} (process {os.getpid()})"
    write_json_atomic(folder / HOLD_FILE, {"asked_utc": utc_now(), "by": who})


def release(folder: Path) -> bool:
    """Let a held run go on; whether it had been asked to hold."""
    try:
        (folder / HOLD_FILE).unlink()
    except FileNotFoundError:
        return False
    return True


def asker(folder: Path) -> str:
    try:
        return str(json.loads((folder / HOLD_FILE).read_text()).get("by", "someone"))
    except (OSError, ValueError):
        return "someone"


def last_pause(manifest: Manifest) -> dict:
    """The last hold of the run's session ({} when it was never held)."""
    pauses = manifest.session.pauses if manifest.sessions else []
    return pauses[-1] if pauses else {}


def held_now(manifest: Manifest) -> dict | None:
    """The hold the run is in now (its session's last, not ended), or None."""
    last = last_pause(manifest)
    return last if last and "to_utc" not in last and "refused" not in last else None


def held_seconds(manifest: Manifest) -> float:
    """How long this session has been held so far, ended holds only."""
    pauses = manifest.session.pauses if manifest.sessions else []
    return float(sum(p.get("held_s", 0.0) for p in pauses))
