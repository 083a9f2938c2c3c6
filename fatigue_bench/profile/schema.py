"""The test profile: every setting of a campaign, with units in the key names.

The defaults are the default bench card and the paper's benchmark (``docs/bench.md``
sections 1 and 3). A profile file overrides only what differs; ``extends``
chains profiles. Validation is pydantic v2 with ``extra="forbid"`` so that a
misspelt key is an error, never silently ignored.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from ..spec.statistics import STATISTICS
from .bench_schema import Bench, Damage, EndStops, Friction, Sensors, Structure, Valve
from .control_schema import Control
from .fields import NAME, Section, _f, deep_merge, flatten, partial, printable
from .force_schema import ForceReference
from .relative_limits import PLATEAU_RELATIVE, resolve_relative
from .specimen_schema import Machine, SNCurveSpec, Specimen

#: the bench a simulation or the emulator really runs, where it differs from ``bench:``
PlantBench = partial(Bench, "Plant")

StatisticName = Literal[tuple(k for k in STATISTICS if k != "cycle")]  # type: ignore[valid-type]

#: the longest campaign (cycles) a profile or --cycles may ask for
MAX_CYCLES = 10_000_000

__all__ = [
    "Bench", "Damage", "EndStops", "Friction", "Profile", "Sensors", "SNCurveSpec", "Specimen",
    "Structure", "Valve",
]  # fmt: skip


# --- references --------------------------------------------------------------


class PositionReference(Section):
    """The jerk-limited (double S) point-to-point move and the rests around it."""

    start_m: float = _f(-0.227, "Rest position at the start and end of a cycle", ge=-5, le=5)
    end_m: float = _f(0.227, "End of the forward move, next to the structure", ge=-5, le=5)
    v_max_m_s: float = _f(0.48, "Velocity limit", gt=0, le=10)
    a_max_m_s2: float = _f(5.8, "Acceleration limit", gt=0, le=1e3)
    j_max_m_s3: float = _f(
        5.8**2 / 0.48, "Jerk limit (a_max^2/v_max: triangular acceleration)", gt=0, le=1e6
    )
    rest_before_s: float = _f(0.7, "Rest at start_m before the forward move", ge=0, le=3600)
    rest_after_s: float = _f(0.6, "Rest at start_m after the backward move", ge=0, le=3600)


class Switching(Section):
    """The hybrid supervisor: when to go from position to force control and back."""

    strategy: str = _f(
        "desired-position",
        "desired-position: the paper's (switch when y_d crosses the threshold); contact: from "
        "there, creep on to the structure in position control and switch on sensed contact",
        max_length=64,
    )
    threshold_m: float = _f(
        0.2268,
        "Switch when the desired position crosses this value (the paper: best at or above "
        "0.2265; `fatigue-bench design` prints the force error it sets at the switch)",
        ge=-5,
        le=5,
    )
    release: Literal["threshold", "force-end"] = _f(
        "threshold",
        "Back to position control: threshold (the paper's: once the force is back at the "
        "baseline and y_d, moving back, is at or below threshold_m) or force-end (at the force "
        "reference's end, before the backward move leaves the structure)",
    )
    approach_speed_m_s: float = _f(
        0.0005, "contact strategy: speed of the creep towards the structure", gt=0, le=0.05
    )
    approach_lead_m: float = _f(
        2.0e-5,
        "soft-landing: how far the creep's reference may run ahead of the carriage",
        gt=0,
        le=0.01,
    )
    contact_detect_n: float = _f(
        5.0,
        "contact strategy: force that counts as contact (load cell, else observer)",
        gt=0,
        le=1e5,
    )


class References(Section):
    """Position move, force profile and switching (``docs/bench.md`` section 3)."""

    position: PositionReference = PositionReference()
    force: ForceReference = ForceReference()
    switch: Switching = Switching()


# --- campaign, acceptance, outputs --------------------------------------------


class Campaign(Section):
    """How many cycles, the seed, and which cycles keep full traces."""

    cycles: int = _f(1000, "Number of cycles", ge=1, le=MAX_CYCLES)
    seed: int = _f(2000, "Seed of every random stream (sensor noise)", ge=0, le=2**63 - 1)
    trace_schedule: Literal["log", "none"] = _f(
        "log", "log: first, last, 1-2-5 per decade and the worst; none: only trace_cycles"
    )
    trace_cycles: list[Annotated[int, Field(ge=1, le=MAX_CYCLES)]] = _f(
        [], "Extra cycles to keep full traces of", max_length=10_000
    )
    trace_every: int = _f(
        0, "Also keep the full trace of every N-th cycle (0: none)", ge=0, le=MAX_CYCLES
    )
    reference_cycle: int = _f(
        1, "The cycle whose measured stiffness is the reference", ge=1, le=MAX_CYCLES
    )
    worst_statistic: StatisticName = _f(
        "force_max_err_n", "The statistic whose largest value names the worst cycle (traced)"
    )
    hold: Literal["under-control", "safe-state"] = _f(
        "under-control",
        "How 'fatigue-bench pause' holds the bench: under-control (the controller holds "
        "the end of the cycle) or safe-state (the bench in its safe state, homed again "
        "before the next cycle)",
    )
    in_contact: bool = _f(
        False, "Stay in contact for the whole test: the approach in cycle 1, the release "
        "in the last; every cycle is one segment of the waveform's load cycles (a classic "
        "force-controlled fatigue test: millions of load cycles, a journal entry a segment)",
    )  # fmt: skip


class Safety(Section):
    """Limits checked on the sensed signals every sample on a real bench (--plant udp://)."""

    position_min_m: float = _f(
        -0.245, "Lowest position allowed (the end stop is at -L/2)", ge=-5, le=5
    )
    position_max_m: float = _f(0.245, "Highest position allowed", ge=-5, le=5)
    max_pressure_pa: float = _f(7.5e5, "Highest chamber pressure allowed (absolute)", gt=0, le=1e7)
    max_contact_force_n: float = _f(1500.0, "Highest load-cell force allowed", gt=0, le=1e7)
    max_following_error_m: float = _f(
        0.06, "Largest |y - y_d| allowed under position control", gt=0, le=5
    )
    link_timeout_s: float = _f(0.05, "No sensor frame for this long: the link is lost", gt=0, le=60)
    max_lost_fraction: float = _f(
        0.1, "Largest share of lost sensor frames over the last 100 samples", gt=0, le=1
    )


class Limit(Section):
    """An acceptance limit on one per-cycle statistic."""

    min: float | None = _f(None, "Smallest acceptable value", ge=-1e12, le=1e12)
    max: float | None = _f(None, "Largest acceptable value", ge=-1e12, le=1e12)
    within_pct: float | None = _f(
        None,
        "For a statistic of the load (force_peak_n, load_mae_n, ...): within +-X % of the "
        "profile's plateau (references.force.plateau_n); min and max follow the plateau",
        gt=0,
        le=100,
    )
    max_pct: float | None = _f(
        None,
        "For a statistic of the load: at most X % of the profile's plateau; max follows it",
        gt=0,
        le=1000,
    )
    action: Literal["indicate", "stop"] = _f(
        "indicate", "indicate: the cycle fails acceptance; stop: the test ends at that cycle"
    )

    @model_validator(mode="after")
    def _at_least_one(self):
        if (self.within_pct is not None or self.max_pct is not None) and (
            self.min is None and self.max is None
        ):
            raise ValueError(
                "within_pct and max_pct are % of the plateau: they judge the load's "
                f"statistics only ({', '.join(PLATEAU_RELATIVE)}); give min or max here"
            )
        if self.min is None and self.max is None:
            raise ValueError("a limit needs min, max or both")
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ValueError(f"min ({self.min}) is larger than max ({self.max})")
        return self

    def breaks(self, values):
        """Where ``values`` (a number or an array) break the limit; NaN breaks every limit."""
        v = np.asarray(values, dtype=float)
        bad = np.isnan(v)
        if self.max is not None:
            bad |= v > self.max
        if self.min is not None:
            bad |= v < self.min
        return bad

    def text(self, ge: str = ">=", le: str = "<=") -> str:
        """The limit as people read it (see :func:`limit_text`)."""
        return limit_text(self.min, self.max, ge, le)


def limit_text(low: float | None, high: float | None, ge: str = ">=", le: str = "<=") -> str:
    """A limit as people read it, in the terminal, the reports and JUnit alike: ``[-0.6, 0.6]``
    when two-sided (short: it stays on one line on a phone), ``<= 1.6`` or ``>= 0`` else."""
    if low is not None and high is not None:
        return f"[{low:g}, {high:g}]"
    if low is not None:
        return f"{ge} {low:g}"
    return f"{le} {high:g}" if high is not None else ""


class Outputs(Section):
    """Where and what a run writes."""

    directory: str = _f(
        "reports", "Parent folder of run folders (relative to the working dir)", max_length=1024
    )

    @field_validator("directory")
    @classmethod
    def _printable(cls, v: str) -> str:
        return printable(v)

    csv: bool = _f(
        True, "Also keep a CSV text mirror of the per-cycle table, appended cycle by cycle"
    )
    report: bool = _f(True, "Write plots and the HTML report at the end of a run")


class Profile(Section):
    """A fatigue-test profile."""

    name: str = _f(..., "Short name of the profile (used in run folder names)", min_length=1)
    description: str = _f("", "One line saying what the profile is for", max_length=300)
    bench: Bench = Bench()
    plant: PlantBench | None = _f(  # type: ignore[valid-type]
        None,
        "The bench the simulation and the emulator really run, where it differs from "
        "bench: (any subset of its keys). The controller, its design and its observers see "
        "only bench:, as on a real bench known from its card",
    )
    specimen: Specimen = Specimen()
    machine: Machine = Machine()
    references: References = References()
    control: Control = Control()
    campaign: Campaign = Campaign()
    acceptance: dict[str, Limit] = _f({}, "Per-cycle statistic name -> {min, max}")

    @model_validator(mode="before")
    @classmethod
    def _relative_limits(cls, data):
        return resolve_relative(data)

    @field_validator("name")
    @classmethod
    def _safe_name(cls, v: str) -> str:
        if not NAME.fullmatch(v):
            raise ValueError(
                "a name is 1 to 64 letters, digits, '.', '_', '-' or '+', starting with a letter "
                "or digit: it names the run folders (no '/', spaces or control characters)"
            )
        return v

    @field_validator("description")
    @classmethod
    def _printable_description(cls, v: str) -> str:
        return printable(v)

    safety: Safety = Safety()
    outputs: Outputs = Outputs()

    def true_bench(self) -> Bench:
        """The bench as it is: ``bench:`` with ``plant:`` laid over it (``bench:`` when the
        profile states no plant of its own)."""
        if self.plant is None:
            return self.bench
        stated = self.plant.model_dump(exclude_none=True)
        return Bench.model_validate(deep_merge(self.bench.model_dump(), stated))

    def plant_differences(self) -> dict[str, tuple]:
        """``{key under bench: (the card's value, the plant's)}`` where they differ."""
        if self.plant is None:
            return {}
        card = flatten(self.bench.model_dump(mode="json"))
        plant = flatten(self.true_bench().model_dump(mode="json"))
        return {k: (card[k], plant[k]) for k in card if card[k] != plant[k]}


#: Top-level sections a profile without ``extends`` must state (they may be ``{}``).
REQUIRED_ROOT_SECTIONS = ("bench", "references", "campaign")
