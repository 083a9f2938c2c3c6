"""``pause`` and ``continue``: hold a running campaign at the end of its cycle, and go on."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from ..profile import InputError
from .app import app, console

_RunDir = Annotated[Path, typer.Argument(help="The folder of a run going on.")]
_Wait = Annotated[
    float,
    typer.Option("--wait", min=0.0, metavar="SECONDS",
                 help="How long to wait for the run to say it holds (0: do not wait)."),
]  # fmt: skip


def _running(run_dir: Path):
    """The manifest of the run going on in ``run_dir``; InputError when none is."""
    from ..store.rundir import RunFolder

    folder = RunFolder.open(run_dir)
    manifest = folder.read().manifest
    if manifest.status != "running" or folder.lock.writer_alive() is False:
        how = manifest.status if manifest.status != "running" else "its process has died"
        raise InputError.single(
            str(run_dir), f"no run is going on there ({how}): only a running campaign is held"
        )
    return folder


@app.command()
def pause(run_dir: _RunDir, wait: _Wait = 60.0) -> None:
    """Hold a running campaign at the end of its cycle, the bench as its profile says
    (campaign.hold: under-control or safe-state), until 'fatigue-bench continue'. The
    same process and session go on afterwards; the manifest records every hold."""
    from ..store.hold_request import ask, asked, held_now, last_pause

    folder = _running(run_dir)
    if asked(run_dir):
        raise InputError.single(str(run_dir), "is held already: 'fatigue-bench continue' it")
    ask(run_dir)
    end = time.monotonic() + wait
    while time.monotonic() < end:
        manifest = folder.read().manifest
        held, last = held_now(manifest), last_pause(manifest)
        if held is not None:
            console.print(f"held after cycle {held['after_cycle']} ({held['mode']}) since "
                          f"{held['from_utc']}: go on with 'fatigue-bench continue {run_dir}'",
                          highlight=False, soft_wrap=True)  # fmt: skip
            return
        if "refused" in last and not asked(run_dir):
            raise InputError.single(str(run_dir), f"the hold was refused: {last['refused']}")
        if manifest.status != "running":
            raise InputError.single(str(run_dir), f"the run ended ({manifest.status}) first")
        time.sleep(0.1)
    then = f"go on with 'fatigue-bench continue {run_dir}'"
    console.print(f"asked: the run holds at the end of its cycle; {then}", highlight=False,
                  soft_wrap=True)  # fmt: skip


@app.command(name="continue")
def continue_(run_dir: _RunDir) -> None:
    """Let a held campaign go on ('fatigue-bench pause'), in the same process and session."""
    from ..store.hold_request import release

    _running(run_dir)
    if not release(run_dir):
        raise InputError.single(str(run_dir), "is not held: nothing to continue")
    console.print(f"continued: {run_dir}", highlight=False, soft_wrap=True)
