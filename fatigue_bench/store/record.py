"""The run record: a run folder's metadata as typed models, and what a reader reads of it.

:class:`Manifest` (``manifest.json``: versions, seed, the seal a resume checks, one entry
per session, status and why) and :class:`Summary` (``summary.json``: the campaign's
aggregates and its verdict) are pydantic models; unknown keys (a newer tool's) are kept.
:class:`RunRecord`, from ``RunFolder.open(path).read()``, is what every reader of a run
uses (the report, ``watch``, JUnit, the comparison, a sweep's rows, a resume): no other
module names a file of the run folder.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from ..profile.errors import InputError
from ..profile.schema import Limit

if TYPE_CHECKING:
    import pandas as pd

#: the files of a run folder, by what they hold
MANIFEST, PROFILE, SUMMARY = "manifest.json", "profile.yaml", "summary.json"
TABLE, MIRROR, JOURNAL, PARTS, TRACES = (
    "cycles.parquet",
    "cycles.csv",
    "journal.bin",
    "cycles.parts",
    "traces",
)
#: a sweep folder's specification (a sweep folder is not a run folder)
SWEEP_SPEC = "sweep.json"
#: what a finished run has that a running one does not
FINISHED_OUTPUTS = (SUMMARY, TABLE)


class _Model(BaseModel):
    model_config = ConfigDict(extra="allow", validate_assignment=False)


class Seal(_Model):
    """What a resume checks before it goes on."""

    profile_sha256: str
    journal: str
    record_bytes: int
    part_rows: int
    tool_version: str


class SessionEntry(_Model):
    """One session of a run: from its start (or resume) to its end."""

    started_utc: str | None = None
    from_cycle: int = 1
    plant: str = "simulated"
    command: str = ""
    ended_utc: str | None = None
    to_cycle: int | None = None
    status: str | None = None
    #: the holds of the session (``fatigue-bench pause``): after which cycle, from and to
    #: when, for how long, how (campaign.hold)
    pauses: list[dict[str, Any]] = []


class End(_Model):
    """How the test ended: ``how`` (completed, run-out, specimen-failure, limit-stop,
    interrupted, aborted), at which cycle, and why."""

    how: str
    cycle: int
    reason: str = ""


class Manifest(_Model):
    """Defaults stand for what a reader may find missing; a resume needs the seal."""

    tool: str = "fatigue-bench"
    version: str = ""
    python: str = ""
    platform: str = ""
    dependencies: dict[str, str] = {}
    profile: str = ""
    seed: int | None = None
    plant: str = "simulated"
    seal: Seal | None = None
    resolved_profile: dict[str, Any] = {}
    planned_cycles: int = 0
    completed_cycles: int = 0
    status: str = "running"
    reason: str = ""
    started_utc: str | None = None
    ended_utc: str | None = None
    sessions: list[SessionEntry] = []
    command: str = ""
    end: End | None = None
    test_record: dict[str, Any] | None = None
    #: where the profile's plant differs from its card: ``{bench key: [card, plant]}``
    plant_differs: dict[str, list] = {}

    @property
    def session(self) -> SessionEntry:
        """The last (or present) session."""
        return self.sessions[-1]

    def dump(self) -> dict:
        data = self.model_dump(mode="json")
        data["sessions"] = [s.model_dump(mode="json", exclude_none=True) for s in self.sessions]
        for s in data["sessions"]:
            if not s.get("pauses"):
                s.pop("pauses", None)  # said only of a session that was held
        for key in ("end", "test_record", "plant_differs"):
            if not data[key]:
                del data[key]
        return data


class Worst(_Model):
    statistic: str
    cycle: int = 0
    value: float | None = None


class Summary(_Model):
    profile: str
    status: str
    end: End | None = None
    completed_cycles: int
    planned_cycles: int
    partial: bool = False
    worst: Worst | None = None
    #: per statistic: count, mean, std, min, max, p50, p95, p99
    statistics: dict[str, dict[str, Any]] = {}
    #: judged, passed, failing_cycles, failing_cycle_list, limits (per statistic)
    acceptance: dict[str, Any] = {}
    notes: list[str] = []
    paper_benchmark: bool = False
    traces: list[str] = []
    test_record: dict[str, Any] = {}

    def dump(self) -> dict:
        return self.model_dump(mode="json")


def parse_manifest(raw: bytes | str, where: Path, sealed: bool = True) -> Manifest:
    """The manifest in ``raw``, or an :class:`InputError` naming ``where`` (``sealed``: it
    must hold the seal a resume checks)."""
    try:
        data = json.loads(raw)
        if not isinstance(data, dict) or (sealed and "seal" not in data):
            raise ValueError("not the manifest of a run of this version of fatigue-bench")
        return Manifest.model_validate(data)
    except (ValueError, ValidationError) as exc:  # JSONDecodeError is a ValueError
        first = str(exc).splitlines()[0] if isinstance(exc, ValidationError) else str(exc)
        raise InputError.single(
            str(where),
            f"is damaged or from an older fatigue-bench and cannot be read ({first}); the "
            "run folder cannot be resumed: start a new run (its completed cycles stay in "
            "cycles.csv)",
        ) from None


@dataclass
class RunRecord:
    """A run folder as a reader sees it, read without locking or writing anything."""

    path: Path
    manifest: Manifest
    #: None while the run has not finished (or it was killed)
    summary: Summary | None
    profile_text: str
    #: the process writing the run as it was read ('': none)
    writer: str = ""
    _limits: dict[str, Limit] | None = field(default=None, repr=False)

    @property
    def finished(self) -> bool:
        return self.summary is not None and (self.path / TABLE).is_file()

    @property
    def resolved(self) -> dict[str, Any]:
        """The resolved profile as dotted keys (as sealed in the manifest)."""
        return self.manifest.resolved_profile

    @property
    def profile(self) -> dict[str, Any]:
        """The resolved profile as stored (a nested dict; {} if it cannot be parsed)."""
        return profile_of(self.profile_text)

    @property
    def limits(self) -> dict[str, Limit]:
        """The profile's acceptance limits, as it judged them (their action included)."""
        if self._limits is None:
            self._limits = limits_of(self.profile)
        return self._limits

    def table(self, columns: list[str] | None = None) -> pd.DataFrame:
        """The per-cycle table: ``cycles.parquet`` once the run is finished, else the
        rows completed so far (``cycles.csv``; empty when there is none yet)."""
        import pandas as pd  # here: a run imports this module before its first cycle

        if (self.path / TABLE).is_file() and self.summary is not None:
            return pd.read_parquet(self.path / TABLE, columns=columns)
        mirror = self.path / MIRROR
        try:
            table = pd.read_csv(mirror)
        except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError):
            return pd.DataFrame(columns=columns or [])
        return table[columns] if columns else table

    # --- traces ------------------------------------------------------------------
    def trace_path(self, cycle: int) -> Path:
        return self.path / TRACES / f"cycle-{cycle:06d}.parquet"

    def traced_cycles(self) -> list[int]:
        """Cycles with a complete stored trace (not the partial one of a cycle cut short)."""
        found = [p.stem[6:] for p in (self.path / TRACES).glob("cycle-*.parquet")]
        return sorted(int(s) for s in found if s.isdigit())

    def trace(self, cycle: int, columns: list[str] | None = None) -> pd.DataFrame:
        import pandas as pd

        return pd.read_parquet(self.trace_path(cycle), columns=columns)


def limits_of(profile: dict) -> dict[str, Limit]:
    """The acceptance limits of a stored profile (a nested dict)."""
    out = {}
    for name, spec in (profile.get("acceptance") or {}).items():
        try:
            out[name] = Limit.model_validate(spec)
        except ValidationError:
            continue
    return out


def profile_of(text: str) -> dict:
    """A stored profile's text as a nested dict ({} if it cannot be parsed)."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        return {}
    return data if isinstance(data, dict) else {}


def read_summary(path: Path) -> Summary | None:
    try:
        return Summary.model_validate(json.loads(path.read_text()))
    except FileNotFoundError:
        return None


def is_sweep_folder(path: Path) -> bool:
    return (path / SWEEP_SPEC).is_file()


def is_run_folder(path: Path) -> bool:
    return (path / MANIFEST).is_file()
