"""The steps of ``run`` after parsing: open the session, run it with its display, report."""

from __future__ import annotations

import threading
from pathlib import Path

from rich.markup import escape

from ..campaign.backend import BenchUnavailable
from ..campaign.finish import FinishError
from ..campaign.inputs import load_checked, load_for_run
from ..campaign.session import Session, new_run, resume_run
from ..profile.errors import InputError
from ..profile.schema import Profile
from ..sim.priming import prime
from .app import EXIT_ABORTED, EXIT_BAD_INPUT, console, err_console
from .benches import bench_factory
from .options import settings as parse_settings
from .run_display import drawing_progress, report_outcome, run_with_display


def open_session(
    profile, cycles, out, seed, resume, plant, settings, command, identify=False
) -> tuple[Session, Profile]:
    import typer

    try:
        if resume is not None:
            if profile is not None or seed is not None or out is not None or settings or identify:
                raise InputError.single(
                    "--resume",
                    "takes the run's own profile.yaml, seed and folder: give no PROFILE, "
                    "--seed, --set, --identify or --out with it",
                )
            session = resume_run(resume, load_checked, bench_factory, plant, cycles, command)
        else:
            prof = load_for_run(profile or "brun2000", parse_settings(settings), cycles, seed)
            if identify:
                prof = _identified(prof, profile or "brun2000", plant or "simulated", out)
            factory = bench_factory(plant or "simulated")
            session = new_run(prof, factory, plant or "simulated", out, command, prime=prime)
    except BenchUnavailable as exc:
        err_console.print(f"error: {exc}", highlight=False)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    for note in session.notes:
        err_console.print(f"[yellow]note[/]: {escape(note)}", highlight=False, markup=True)
    prof = session.runner.profile
    if resume is None:
        from ..campaign.assembly import profile_notes

        for note in profile_notes(prof, valve=True):
            err_console.print(f"[yellow]note[/]: {escape(note)}", highlight=False, markup=True)
    return session, prof


def _identified(prof: Profile, spec: str, plant: str, out: Path | None) -> Profile:
    """``run --identify``: the bench identified first (beside the run's folder), the
    controller designed on what was found."""
    import typer

    from ..store.rundir import new_run_dir
    from .identify_cmd import identify_into

    parent = Path(prof.outputs.directory)
    folder = (
        out.with_name(out.name + "-identify")
        if out
        else new_run_dir(parent, f"identify-{prof.name}")
    )
    found, paths = identify_into(prof, spec, plant, folder)
    if "bench" not in paths:
        raise typer.Exit(EXIT_ABORTED)
    console.print(f"designing on the card identified in {folder}", highlight=False)
    return found.designed_on()


def run_session(session: Session, prof: Profile, quiet: bool, should_stop):
    import typer

    try:
        outcome = run_with_display(session, quiet, should_stop)
    except FinishError as exc:
        err_console.print(f"error: {exc}", highlight=False)
        raise typer.Exit(EXIT_ABORTED) from None
    report_outcome(outcome, prof, quiet)
    return outcome


def preload_report() -> threading.Thread:
    """The report's libraries (pandas, matplotlib, about a second) imported on a thread
    while the campaign runs: the cycle kernel releases the GIL (``sim/kernel.py``), so on
    a second core they are there when the last cycle ends. A failure here is left for
    the report itself to meet and say. The thread is not a daemon: the interpreter waits
    for it before it exits, never finalizing in the middle of an import."""

    def load() -> None:
        try:
            from ..outputs import report  # noqa: F401
            from ..outputs.plots import _plt

            _plt()
        except Exception:  # noqa: BLE001,S110  (draw_report imports them again, and says)
            pass

    thread = threading.Thread(target=load, name="preload-report")
    thread.start()
    _PRELOAD["thread"] = thread
    return thread


#: the thread of :func:`preload_report`, joined before the report forks its workers
_PRELOAD: dict[str, threading.Thread | None] = {"thread": None}


def draw_report(folder: Path, interrupted: bool = False) -> None:
    import typer

    again = " again" if interrupted else ""
    try:  # the line first, inside: a Ctrl-C the moment it shows still skips the report cleanly
        err_console.print(f"  drawing the report (Ctrl-C{again} to skip it)", highlight=False)
        preload, _PRELOAD["thread"] = _PRELOAD["thread"], None
        if preload is not None:  # a fork while it imports would copy a held import lock
            preload.join()
        from ..outputs.report import build_report

        said: list[str] = []
        with drawing_progress(said) as progress:
            paths = build_report(folder, progress=progress)
        console.print(f"  report: {paths['report']} ({said[0]})", highlight=False, soft_wrap=True)
    except KeyboardInterrupt:
        err_console.print(
            f"  report skipped (interrupted); the data is intact: draw it "
            f"with 'fatigue-bench report {folder}'",
            highlight=False,
        )
        raise typer.Exit(EXIT_ABORTED) from None
    except Exception as exc:  # noqa: BLE001  (the data is safe; say so and go on)
        err_console.print(
            f"  the report could not be drawn ({type(exc).__name__}: {exc}); the data is "
            f"intact: rebuild it with 'fatigue-bench report {folder}'",
            highlight=False,
        )


def write_junit_for(folder: Path, path: Path) -> None:
    """The run's verdict as JUnit XML at ``path`` (said, not fatal, when it cannot be)."""
    from ..outputs.junit import write_junit

    try:
        write_junit(folder, path)
    except OSError as exc:
        err_console.print(f"warning: could not write {path}: {exc.strerror or exc}",
                          highlight=False)  # fmt: skip
