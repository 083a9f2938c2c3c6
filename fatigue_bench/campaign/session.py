"""Starting and resuming a campaign: every rule about run folders, in one place.

:func:`new_run` reaches the bench before anything is written, then creates the run
folder (never over an existing one), seals the manifest and starts the journal.
:func:`resume_run` takes the folder's lock, checks that nothing a resume relies on has
changed (the resolved profile, the journal's layout, the tool's version, the kind of
bench), verifies the journal and goes on from its last good cycle, or only finishes
the run when its cycles are all done. The CLI calls these and prints.
"""

from __future__ import annotations

import hashlib
import importlib.metadata as md
import json
import platform
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..profile.dump import dump_profile
from ..profile.errors import InputError
from ..profile.fields import flatten
from ..profile.loader import plain
from ..profile.schema import MAX_CYCLES, Profile
from ..store.journal import Journal
from ..store.record import Manifest, Seal, SessionEntry
from ..store.rundir import RunFolder, new_run_dir, utc_now
from . import assembly
from .backend import BenchBackend
from .finish import COMPLETED, FAILED_ACCEPTANCE, RunOutcome
from .runner import CampaignRunner, Progress, journal_layout
from .state import CampaignState

DEPENDENCIES = (
    "numpy",
    "scipy",
    "numba",
    "pandas",
    "pyarrow",
    "pydantic",
    "PyYAML",
    "typer",
    "rich",
    "matplotlib",
)
#: keys a resume may change (how a hold is done changes no cycle)
RESUMABLE_CHANGES = ("campaign.cycles", "campaign.hold")

BenchFactory = Callable[[Profile], BenchBackend]


def _versions() -> dict[str, str]:
    out = {}
    for name in DEPENDENCIES:
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            out[name] = "not installed"
    return out


def sealed_profile(profile: Profile) -> dict:
    """The resolved profile as plain data, without what a resume may change."""
    flat = flatten(plain(profile))
    return {k: v for k, v in flat.items() if k not in RESUMABLE_CHANGES}


def profile_hash(profile: Profile) -> str:
    text = json.dumps(sealed_profile(profile), sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def plant_kind(plant: str) -> str:
    """simulated, udp, or a plug-in's name: what must match for a run to resume."""
    if plant == "simulated":
        return plant
    return "udp" if plant.startswith("udp://") else plant.partition(":")[0]


@dataclass
class Session:
    """A campaign ready to run (new or resumed), and what preparing it had to say."""

    runner: CampaignRunner
    done_before: int
    notes: list[str] = field(default_factory=list)

    @property
    def folder(self) -> Path:
        return self.runner.folder.path

    def run(
        self,
        should_stop: Callable[[], bool] = lambda: False,
        on_cycle: Callable[[Progress], None] | None = None,
    ) -> RunOutcome:
        try:
            return self.runner.run(should_stop, on_cycle)
        finally:
            self.runner.folder.close()


def check_cycles(option: str, cycles: int) -> None:
    if not 1 <= cycles <= MAX_CYCLES:
        raise InputError.single(option, f"{cycles}: valid: 1 to {MAX_CYCLES} cycles")


def new_run(
    profile: Profile,
    bench_factory: BenchFactory,
    plant: str = "simulated",
    out: Path | None = None,
    command: str = "",
    prime: assembly.Primer | None = None,
) -> Session:
    """A new campaign of ``profile``: the bench is reached first, then the folder is made."""
    bench = bench_factory(profile)
    if profile.campaign.in_contact and bench.kind != "simulated":
        bench.close()
        raise InputError.single("campaign.in_contact", f"a test in contact runs on the "
                                f"simulated bench only (here: {bench.kind}): a device's jobs "
                                "are whole cycles, each from rest to rest")  # fmt: skip
    try:
        bench.warm_up()  # first: a simulated bench may compile aside meanwhile
        controller = assembly.controller(profile, prime=prime)
        bench.connect(controller)  # BenchUnavailable: nothing has been written
        target = (
            out if out is not None else new_run_dir(Path(profile.outputs.directory), profile.name)
        )
        folder = RunFolder.create(target, command)
    except BaseException:
        bench.close()
        raise
    layout = journal_layout(controller, bench)
    now = utc_now()
    folder.write_profile(dump_profile(profile))
    manifest = Manifest(
        version=__version__,
        python=sys.version.split()[0],
        platform=platform.platform(),
        dependencies=_versions(),
        profile=profile.name,
        seed=profile.campaign.seed,
        plant=plant,
        seal=Seal(
            profile_sha256=profile_hash(profile),
            journal=layout.signature,
            record_bytes=layout.record_bytes,
            part_rows=layout.part_rows,
            tool_version=__version__,
        ),
        resolved_profile=sealed_profile(profile),
        planned_cycles=profile.campaign.cycles,
        started_utc=now,
        sessions=[SessionEntry(started_utc=now, from_cycle=1, plant=plant, command=command)],
        command=command,
        plant_differs={k: list(v) for k, v in profile.plant_differences().items()},
    )
    state = CampaignState()
    journal = Journal(folder.path, layout, profile.outputs.csv, durable=bench.kind != "simulated")
    folder.write_manifest(manifest)
    journal.start(state.to_array(), controller.snapshot(), bench.snapshot())
    runner = CampaignRunner(
        profile, folder, bench, controller, journal, manifest, state, 1, profile.campaign.cycles
    )
    return Session(runner, 0)


def refuse_changes(path: Path, manifest: Manifest, profile: Profile) -> None:
    """InputError when ``profile`` (a run folder's profile.yaml, read back) is not the one
    its run was sealed with (another version of the tool, or an edit since)."""
    seal = manifest.seal
    if seal.tool_version != __version__:
        raise InputError.single(
            str(path),
            f"was started with fatigue-bench {seal.tool_version}, this is {__version__}: "
            "a resume goes on with the version that started the run, so that every cycle is "
            "computed the same way; install that version to resume it",
        )
    if seal.profile_sha256 == profile_hash(profile):
        return
    was, now = manifest.resolved_profile, sealed_profile(profile)
    changed = sorted(k for k in set(was) | set(now) if was.get(k) != now.get(k))
    if changed and all(k not in was for k in changed):  # keys a later version added
        raise InputError.single(
            str(path / "profile.yaml"),
            f"was started by an earlier fatigue-bench, whose profiles had no "
            f"{', '.join(changed[:6])}{' ...' if len(changed) > 6 else ''}: a resume goes on "
            "with the version that started the run, so that every cycle is computed the same "
            "way; install that version to resume it, or start a new run",
        )
    detail = "; ".join(f"{k}: {was.get(k)!r} -> {now.get(k)!r}" for k in changed[:8])
    raise InputError.single(
        str(path / "profile.yaml"),
        f"was changed since the run started ({detail or 'its content'}): a resumed run goes on "
        "exactly as it began, or its table would mix two campaigns; only campaign.cycles "
        "may change (--cycles N extends a run); undo the edit, or start a new run",
    )


def resume_run(
    path: Path,
    load: Callable[[Path], Profile],
    bench_factory_for: Callable[[str], BenchFactory],
    plant: str | None = None,
    cycles: int | None = None,
    command: str = "",
) -> Session:
    """Go on with the run in ``path``, or finish it if its cycles are all done."""
    folder = RunFolder.take(path, command)
    try:
        return _resume(folder, load, bench_factory_for, plant, cycles, command)
    except BaseException:
        folder.close(refused=True)
        raise


def _same_plant(path: Path, manifest: Manifest, plant: str | None) -> str:
    """The plant a resume goes on with: the run's own, or another of the same kind."""
    ran_on = manifest.plant
    if plant is None:
        return ran_on
    if plant_kind(plant) != plant_kind(ran_on):
        raise InputError.single(
            "--plant",
            f"'{plant}': {path} ran on '{ran_on}'; a run resumes on the same kind "
            f"of bench (leave --plant out, or give another address of the same kind)",
        )
    return plant


def finished_and_whole(folder: RunFolder, manifest: Manifest) -> bool:
    """Whether the run has finished and its folder still holds every output of its end
    (a summary or table lost since is written again from the journal by a resume)."""
    return manifest.status in (COMPLETED, FAILED_ACCEPTANCE) and not folder.missing_outputs()


def _refuse_finished(folder: RunFolder, manifest: Manifest, done: int, ended: bool,
                     planned: int) -> None:  # fmt: skip
    """A finished run has nothing to resume (but a run not finished off is finished, and
    one whose summary or table was lost has them written again from its journal)."""
    path = folder.path
    final = finished_and_whole(folder, manifest)
    if final and ended:
        end = manifest.end
        raise InputError.single(
            str(path),
            f"ended at cycle {end and end.cycle} ({end and end.reason}): nothing to resume",
        )
    if final and done >= planned:
        raise InputError.single(
            str(path),
            f"is already complete ({done} of {planned} cycles): nothing to resume; give "
            f"--cycles N with N > {done} to extend it",
        )
    if done > planned:
        raise InputError.single(
            "--cycles", f"{planned}: the run has {done} cycles already; give more to extend it"
        )


def _resume(folder, load, bench_factory_for, plant, cycles, command) -> Session:
    path = folder.path
    manifest = folder.read_manifest(sealed=True)
    plant = _same_plant(path, manifest, plant)
    profile = load(folder.profile_path)
    refuse_changes(path, manifest, profile)
    planned = profile.campaign.cycles if cycles is None else cycles
    check_cycles("--cycles", planned)
    if profile.campaign.in_contact and planned != profile.campaign.cycles:
        raise InputError.single("--cycles", f"{planned}: a test in contact releases at its "
                                f"planned cycle ({profile.campaign.cycles}); resume it "
                                "without --cycles")  # fmt: skip
    bench = bench_factory_for(plant)(profile)
    try:
        bench.warm_up()
        controller = assembly.controller(profile)
        layout = journal_layout(controller, bench)
        if layout.signature != manifest.seal.journal:
            raise InputError.single(
                str(path),
                f"was written with another journal layout ({manifest.seal.journal}, "
                f"this version writes {layout.signature}): it cannot be resumed by this version",
            )
        journal = Journal(path, layout, profile.outputs.csv, durable=bench.kind != "simulated")
        recovery = journal.recover()
        last, done = recovery.last, recovery.last.cycle
        state = CampaignState.from_array(last.head)
        ended = not state.running
        try:
            _refuse_finished(folder, manifest, done, ended, planned)
        except InputError:
            journal.close()
            raise
        controller.restore(last.controller)
        bench.restore(last.bench)
        if done < planned and not ended:
            bench.connect(controller)
    except BaseException:
        bench.close()
        raise
    manifest.sessions.append(
        SessionEntry(started_utc=utc_now(), from_cycle=done + 1, plant=plant, command=command)
    )
    lost = folder.missing_outputs() if manifest.status in (COMPLETED, FAILED_ACCEPTANCE) else []
    if lost:
        recovery.notes.append(f"{' and '.join(lost)} missing: written again from the journal")
    if recovery.notes:
        manifest.session.repairs = recovery.notes
    manifest.planned_cycles = planned
    manifest.status = "running"
    folder.write_manifest(manifest)
    runner = CampaignRunner(
        profile, folder, bench, controller, journal, manifest, state, done + 1, planned
    )
    return Session(runner, done, recovery.notes)
