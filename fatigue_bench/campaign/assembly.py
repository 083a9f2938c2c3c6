"""The one place a profile becomes the small configs each layer takes.

Below the campaign no function takes a :class:`~fatigue_bench.profile.schema.Profile`:
the plant takes its card (:class:`BenchParams`, :class:`SensorParams`), the references a
:class:`CycleConfig`, the controller a :class:`ControlConfig`, the measurement its
:class:`Measuring`, the counting an :class:`SNCurve`. They are built here, so a renamed
profile field changes this module and the schema, nothing else.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

from ..control.checks import check_control
from ..control.config import ControlConfig
from ..plant.checks import check_plant
from ..plant.params import BenchParams
from ..plant.specimen import AgeingSpecimen
from ..profile.checks import check_plant_card
from ..profile.schema import Profile
from ..references.checks import check_references
from ..references.config import CycleConfig
from ..references.cycle import CycleReference, build_cycle, load_cycles_of
from ..references.notes import duration_notes
from ..references.switching import switch_warning

if TYPE_CHECKING:  # (compiled code: loaded when a run needs it, never by validate or show)
    from collections.abc import Callable

    from ..control.controller import Controller
    from ..fatigue.counting import RainflowCounter, SNCurve
    from ..measure.statistics import Measuring
    from ..plant.sensors import SensorParams
    Primer = Callable[[Profile, Controller], None]  # primes a new run's learning


def bench_card(profile: Profile) -> BenchParams:
    """The bench the profile states (``bench:``): what the controller is designed on."""
    return BenchParams.from_bench(profile.bench)


def plant_card(profile: Profile) -> BenchParams:
    """The bench as it is (``plant:`` over ``bench:``): what a simulation or the emulator
    runs. The controller never sees it."""
    return BenchParams.from_bench(profile.true_bench())


def sensors(profile: Profile) -> SensorParams:
    """The sensors as the card states them (what a design may count on)."""
    from ..plant.sensors import SensorParams

    return SensorParams.from_profile(profile.bench.sensors)


def plant_sensors(profile: Profile) -> SensorParams:
    """The sensors as they are: their resolution and noise on the plant that runs."""
    from ..plant.sensors import SensorParams

    return SensorParams.from_profile(profile.true_bench().sensors)


def specimen(profile: Profile) -> AgeingSpecimen:
    """The structure as it is, ageing under load (a rigid one, or the law off: never)."""
    s = profile.true_bench().structure
    d = s.damage
    on = s.kind == "specimen" and d.enabled
    return AgeingSpecimen(on, s.stiffness_n_m, d.reference_force_n, d.reference_cycles,
                          d.exponent)  # fmt: skip


def cycle_config(profile: Profile) -> CycleConfig:
    r, c = profile.references, profile.campaign
    return CycleConfig(r.position, r.force, r.switch, profile.control.sample_period_s,
                       c.cycles if c.in_contact else 0)  # fmt: skip


def control_config(profile: Profile) -> ControlConfig:
    return ControlConfig(profile.control, cycle_config(profile), profile.bench.sensors.load_cell)


def controller(profile: Profile, bench: BenchParams | None = None, prime: Primer | None = None):
    """The controller, designed on ``bench`` (default: the card), primed by ``prime``."""
    from ..control.controller import Controller

    ctl = Controller(control_config(profile), bench or bench_card(profile))
    if prime is not None:
        prime(profile, ctl)
    return ctl


def cycle_reference(profile: Profile, cycle: int = 1) -> CycleReference:
    """The references of cycle ``cycle`` (a history's load cycles are its approach's)."""
    ref = build_cycle(cycle_config(profile), bench_card(profile))
    w = profile.references.force.waveform
    if w is not None and w.history is not None:
        ref = replace(ref, cycles=load_cycles_of(profile.references.force, cycle - 1))
    return ref


def measuring(profile: Profile, knows_truth: bool, cycle: int = 1) -> Measuring:
    """How cycle ``cycle`` is measured: the valve's range, the plateau, the sensors'
    resolution, whether the bench knows the true contact force (a simulation does), the
    load cycles' targets (a history's: its approach's)."""
    from ..control.pack import GOVERN_SHARE
    from ..measure.statistics import Measuring

    sens = profile.bench.sensors
    u_max = profile.bench.valve.u_max_v
    return Measuring(
        u_max=u_max,
        u_gov=GOVERN_SHARE * u_max if profile.control.position.governor else float("inf"),
        plateau_n=profile.references.force.plateau_n,
        resolution_m=sens.position_resolution_m,
        load_cell=sens.load_cell,
        truth=knows_truth,
        load_floor_n=max(5.0 * sens.load_cell_noise_n, 1.0),
        targets=load_cycles_of(profile.references.force, cycle - 1),
    )


def rainflow_counter(profile: Profile) -> RainflowCounter:
    """The count of the load history. Its classes must span every load a run can see: a
    real bench stops beyond the safety's largest contact force, and a simulated one is
    judged against it, so the range is that force (and a tenth of it below zero, for a
    specimen pulled back at release)."""
    from ..fatigue.counting import RainflowCounter

    top = profile.safety.max_contact_force_n
    return RainflowCounter(-0.1 * top, top)


def sn_curve(profile: Profile) -> SNCurve | None:
    """The profile's S-N curve in loads (N): a stress curve is scaled by the area."""
    from ..fatigue.counting import SNCurve

    spec = profile.specimen.sn_curve
    if spec is None:
        return None
    area = profile.specimen.area_mm2
    amp = spec.amplitude_n if spec.amplitude_n is not None else spec.amplitude_mpa * area
    uts = profile.specimen.ultimate_strength_mpa
    ultimate = uts * area if uts is not None and area is not None else 0.0  # MPa mm^2 = N
    return SNCurve(amp, spec.cycles, spec.exponent, spec.r_ratio, spec.mean_stress, ultimate,
                   spec.walker_gamma or 0.5)  # fmt: skip


# --- what each layer says it cannot run, and what is worth a word ---------------------
def plant_problems(profile: Profile) -> list[tuple[str, str]]:
    """What the card cannot do, and what the plant cannot (where it differs; its RK4 step,
    say, is the simulation's)."""
    out = check_plant(profile.bench, profile.references.force, profile.control)
    if profile.plant is not None and not check_plant_card(profile):  # (else: said there)
        plant = check_plant(profile.true_bench(), profile.references.force, profile.control)
        out += [(_as_plant(path), why) for path, why in plant if (path, why) not in out]
    return out


def _as_plant(path: str) -> str:
    return "plant" + path.removeprefix("bench") if path.startswith("bench.") else path


def reference_problems(profile: Profile) -> list[tuple[str, str]]:
    return check_references(cycle_config(profile), profile.bench)


def control_problems(profile: Profile) -> list[tuple[str, str]]:
    return check_control(control_config(profile))


CHECKS = (plant_problems, reference_problems, control_problems)


def profile_notes(profile: Profile, valve: bool = False) -> list[str]:
    """Everything worth a word about a profile that passed its checks: a switch that will
    break the force limit, a duration typed in the wrong unit; with ``valve``, a valve
    that cannot follow the moves (or has little headroom), which takes the compiled plant
    (``run`` says it; ``validate`` stays quick, ``design`` prints it always)."""
    cfg = cycle_config(profile)
    switch = switch_warning(
        cfg,
        bench_card(profile),
        profile.bench.sensors.pressure_noise_pa,
        profile.acceptance.get("force_max_err_n"),
    )
    differs = profile.plant_differences()
    plant = (
        [
            f"the plant differs from the card in {', '.join(differs)}: a simulation or the "
            "emulator runs the plant, the controller is designed on the card (bench:)"
        ]
        if differs
        else []
    )
    tight = []
    if valve:
        from ..references.feasibility import TIGHT, cycle_feasibility

        feas = cycle_feasibility(cfg, bench_card(profile))
        tight = [feas.text() + " (on the card, bench:)"] if feas.share > TIGHT else []
    return (
        ([switch] if switch else [])
        + tight
        + plant
        + duration_notes(cfg, profile.campaign.cycles)
        + limit_notes(profile)
        + _compensation_note(profile)
    )


def _compensation_note(profile: Profile) -> list[str]:
    """Peak-valley compensation acts on a load phase that starts at the sensed contact."""
    w = profile.references.force.waveform
    timed = (profile.references.switch.strategy in ("soft-landing", "contact")
             and profile.control.force.feedback == "load-cell")  # fmt: skip
    if w is None or not w.compensation.enabled or timed:
        return []
    return ["references.force.waveform.compensation: the load cycles run as planned, "
            "uncompensated: compensation acts on a load phase that starts at the sensed "
            "contact (switch.strategy soft-landing or contact, with control.force.feedback "
            "load-cell)"]  # fmt: skip


def limit_notes(profile: Profile) -> list[str]:
    """Limits that the profile's own references break, or that cannot judge: a band on
    the peak load that does not hold the plateau, a safety window beyond the end stops."""
    notes = []
    plateau = profile.references.force.plateau_n
    peak = profile.acceptance.get("force_peak_n")
    if peak is not None and peak.within_pct is None and peak.breaks(plateau):
        notes.append(
            f"acceptance.force_peak_n {peak.text()} does not hold the profile's own plateau "
            f"({plateau:g} N): every cycle would fail it; say it relative to the plateau "
            "(within_pct: 2) to follow it"
        )
    half, s = profile.bench.stroke_m / 2, profile.safety
    if s.position_min_m < -half or s.position_max_m > half:
        notes.append(
            f"safety.position_min_m/max_m [{s.position_min_m:g}, {s.position_max_m:g}] m lie "
            f"beyond the stroke's ends (+-{half:g} m): the end stops come first, so the "
            "window does not judge there; set it inside the stroke"
        )
    return notes
