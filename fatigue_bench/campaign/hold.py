"""A campaign held between two cycles (``fatigue-bench pause``) until ``continue``: the
bench as ``campaign.hold`` says, the hold recorded with its session in the manifest."""

from __future__ import annotations

import time
from collections.abc import Callable

from ..store.hold_request import asked, asker, release
from ..store.rundir import utc_now
from .backend import HoldRefused


def hold_here(runner, should_stop: Callable[[], bool]) -> None:
    """Hold the runner's bench until the word to continue (or a stop); the manifest says
    so, before and after. A bench that raises meanwhile (a safety stop) ends the run."""
    folder, manifest, bench = runner.folder, runner.manifest, runner.bench
    controller, mode = runner.controller, runner.profile.campaign.hold
    entry = {"after_cycle": runner.next_cycle - 1, "from_utc": utc_now(), "mode": mode,
             "asked_by": asker(folder.path)}  # fmt: skip
    manifest.session.pauses.append(entry)
    hold = getattr(bench, "hold", None)
    if hold is None:
        entry["refused"] = f"a {bench.kind} bench cannot hold: the run went on"
        release(folder.path)
        folder.write_manifest(manifest)
        return
    folder.write_manifest(manifest)
    t0 = time.monotonic()
    try:
        notes = hold(controller, mode, lambda: not asked(folder.path) or should_stop())
    except HoldRefused as exc:
        notes = {"refused": f"{exc}: the run went on"}
        release(folder.path)
    finally:
        entry["to_utc"] = utc_now()
        entry["held_s"] = round(time.monotonic() - t0, 1)
    entry.update(notes or {})
    folder.write_manifest(manifest)
