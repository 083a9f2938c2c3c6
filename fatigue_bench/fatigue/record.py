"""The fields of a test record, in the shape the fatigue-test standards name its fields
(ASTM E466 / E468, E467, ISO 1099): the specimen and the machine as stated, how it was
loaded and what it felt (the largest and smallest load, how far and how often the load
strayed from its tolerance), when it ran (dates, interruptions, resumes, pauses), how
long it lasted and why it ended, and Miner's sum against the stated curve. Built from
the profile's sections, the per-cycle statistics of the recorded signals, the acceptance
verdict and the manifest's sessions (``campaign/test_record.py`` puts them together).
"""

from __future__ import annotations

import math

from ..profile.force_schema import ForceReference
from ..profile.schema import Limit, limit_text
from ..profile.specimen_schema import Machine, SNCurveSpec, Specimen

NOT_STATED = "not stated"
#: the load statistics that define the load's tolerance, the first one judged wins
TOLERANCE_STATISTICS = ("peak_err_pct", "valley_err_pct", "load_max_err_n", "load_mae_n")


def _agg(statistics: dict, name: str, key: str = "mean") -> float | None:
    v = (statistics.get(name) or {}).get(key)
    return v if v is not None and math.isfinite(v) else None


def _stated(value):
    if value is None or value == "":
        return NOT_STATED
    return value


def end_fields(end: dict, status: str, done: int) -> dict:
    """How it ended: failure, run-out, limit, interrupt, completed or aborted, the
    criterion that fired, and the failure's mode where the criterion says it."""
    how = end.get("how", status)
    word = {"specimen-failure": "failure", "run-out": "run-out", "limit-stop": "limit",
            "interrupted": "interrupt"}.get(how, how)  # fmt: skip
    fired = str(end.get("reason") or "")
    return {
        "cycles_completed": done,
        "termination": word,
        "criterion_fired": fired,
        "failure_mode": fired.split(": ", 1)[-1] if word == "failure" else "no failure",
    }


def specimen_fields(sp: Specimen, machine: Machine) -> dict:
    """The specimen and the machine, as stated."""
    g = sp.geometry
    return {
        "specimen_id": _stated(sp.id),
        "material": _stated(sp.material),
        "ultimate_strength_mpa": _stated(sp.ultimate_strength_mpa),
        "yield_strength_mpa": _stated(sp.yield_strength_mpa),
        "preparation": _stated(sp.preparation),
        "specimen_type": _stated(g.type),
        "gauge_length_mm": _stated(g.gauge_length_mm),
        "width_mm": _stated(g.width_mm),
        "thickness_mm": _stated(g.thickness_mm),
        "diameter_mm": _stated(g.diameter_mm),
        "kt": _stated(g.kt),
        "area_mm2": _stated(sp.area_mm2),
        "machine_id": _stated(machine.id),
        "load_cell": _stated(machine.load_cell),
        "force_verification": _stated(machine.force_verification),
        "load_cell_calibration": _stated(machine.load_cell_calibration),
        "environment": _stated(sp.environment),
        "temperature_c": _stated(sp.temperature_c),
        "humidity_pct": _stated(sp.humidity_pct),
        "failure_criterion": _stated(sp.failure_criterion),
        "runout_cycles": _stated(sp.runout_cycles),
    }


def load_fields(area: float | None, statistics: dict) -> dict:
    """The load the specimen felt, and its stresses where the area is stated."""
    loads = {
        "load_max_n": _agg(statistics, "force_peak_n", "max"),
        "load_min_n": _agg(statistics, "force_valley_n", "min"),
        "load_peak_n": _agg(statistics, "force_peak_n"),
        "load_valley_n": _agg(statistics, "force_valley_n"),
        "load_mean_n": _agg(statistics, "load_mean_n"),
        "load_amplitude_n": _agg(statistics, "load_amplitude_n"),
    }
    r = _agg(statistics, "load_r_ratio")
    peak, valley = _agg(statistics, "load_cycle_peak_n"), _agg(statistics, "load_cycle_valley_n")
    if peak is not None and valley is not None:  # a waveform: its load cycles, not the cycle's
        loads.update(load_peak_n=peak, load_valley_n=valley, load_mean_n=0.5 * (peak + valley),
                     load_amplitude_n=0.5 * (peak - valley))  # fmt: skip
        r = valley / peak if peak else None
    stresses = {f"stress_{k[5:-2]}_mpa": (v / area if v is not None else None) if area
                else NOT_STATED
                for k, v in loads.items() if k not in ("load_peak_n", "load_valley_n")}  # fmt: skip
    return {**loads, "r_ratio": r, **stresses}


def strayed_fields(acceptance: dict[str, Limit], statistics: dict, verdict: dict,
                   done: int) -> dict:  # fmt: skip
    """How far the load strayed: against the first load limit the profile judges, the share
    of cycles beyond it and the worst cycle's figure."""
    judged = next((n for n in TOLERANCE_STATISTICS if n in acceptance), None)
    worst = _agg(statistics, "load_max_err_n", "max")
    if judged is None:
        return {"load_tolerance": NOT_STATED, "cycles_beyond_tolerance_pct": None,
                "load_error_worst_n": worst}  # fmt: skip
    lim = acceptance[judged]
    failing = (verdict.get("limits", {}).get(judged) or {}).get("failing_cycles", 0)
    unit = "%" if judged.endswith("_pct") else "N"
    return {
        "load_tolerance": f"{judged} {limit_text(lim.min, lim.max)} {unit}",
        "cycles_beyond_tolerance_pct": 100.0 * failing / done if done else None,
        "load_error_worst_n": worst,
    }


def date_fields(sessions: list) -> dict:
    """When the test ran: its first start, its last end, its interruptions and resumes."""
    if not sessions:
        return {"started_utc": NOT_STATED, "ended_utc": NOT_STATED, "interruptions": 0,
                "resumes": 0, "pauses": 0, "paused_s": 0.0}  # fmt: skip
    ended = [s for s in sessions[:-1] if s.status in ("interrupted", "aborted", None)]
    stops = ", ".join(f"after cycle {s.to_cycle or s.from_cycle - 1} ({s.status or 'killed'})"
                      for s in ended)  # fmt: skip
    pauses = [h for s in sessions for h in s.pauses]
    return {
        "started_utc": sessions[0].started_utc or NOT_STATED,
        "ended_utc": sessions[-1].ended_utc or NOT_STATED,
        "interruptions": f"{len(ended)}: {stops}" if ended else 0,
        "resumes": len(sessions) - 1,
        "pauses": len(pauses),
        "paused_s": float(sum(h.get("held_s") or 0.0 for h in pauses)),
    }


def damage_fields(c: SNCurveSpec | None, statistics: dict) -> dict:
    """The curve Miner's sum is taken against, and the sum at the end."""
    if c is None:
        return {"sn_curve": NOT_STATED, "miner_sum": None}
    s_ref = f"{c.amplitude_n:g} N" if c.amplitude_n is not None else f"{c.amplitude_mpa:g} MPa"
    r = _agg(statistics, "load_r_ratio")
    if c.mean_stress != "none":
        note = f"; other means brought to it by {c.mean_stress}"
    else:
        note = ("" if r is None or abs(r - c.r_ratio) <= 0.05 else
                f"; the test ran at R = {r:.2f}, no mean-stress correction")  # fmt: skip
    return {
        "sn_curve": f"N = {c.cycles:g} (S / {s_ref})^-{c.exponent:g} at R = {c.r_ratio:g}{note}",
        "miner_sum": _agg(statistics, "miner_damage", "max"),
    }


#: how the report and the terminal label each field
def waveform_text(f: ForceReference, in_contact: bool = False) -> str:
    """How the force phase loaded the specimen, in a sentence (``in_contact``: a test that
    landed once and released at its end)."""
    where = ("in one contact (landed in the first cycle, released in the last)" if in_contact
             else "between position moves")  # fmt: skip
    ramp = (f"ramp up {f.ramp_up_s:g} s, hold {f.plateau_n:g} N for {f.hold_s:g} s, ")
    w = f.waveform
    if w is None:
        return f"a trapezoidal load {where}: {ramp}ramp down {f.ramp_down_s:g} s"
    comp = "peak-valley compensated" if w.compensation.enabled else "not compensated"
    if w.blocks is not None or w.history is not None:
        return (f"{w.total_cycles()} {w.shape} load cycles at {w.frequency_hz:g} Hz in "
                f"{w.programme_text()} ({comp}) {where}: {ramp}the load cycles, ramp down "
                f"{f.ramp_down_s:g} s")  # fmt: skip
    valley = w.valley_n(f.plateau_n)
    return (f"{w.cycles} {w.shape} load cycles at {w.frequency_hz:g} Hz between {f.plateau_n:g} "
            f"and {valley:g} N (R = {valley / f.plateau_n:.3g}, {comp}) {where}: {ramp}the "
            f"load cycles, ramp down {f.ramp_down_s:g} s")  # fmt: skip


def history_fields(f: ForceReference, done: int) -> dict:
    """A variable-amplitude history's file, its hash and how much of it ran (or nothing)."""
    w = f.waveform
    h = w.history if w is not None else None
    if h is None:
        return {}
    ran = done * h.per_approach
    passes = f" ({ran / len(h.points_n):.3g} passes)" if ran > len(h.points_n) else ""
    source = f"{h.file} (SHA-256 {h.sha256})" if h.file else "stated in the profile"
    return {"load_history": f"{source}: {len(h.points_n)} turning points, {ran} run in "
                            f"{done} approaches of {h.per_approach}{passes}"}  # fmt: skip


LABELS = {
    "specimen_id": "Specimen",
    "material": "Material",
    "ultimate_strength_mpa": "Ultimate strength (MPa)",
    "yield_strength_mpa": "Yield strength (MPa)",
    "preparation": "Preparation",
    "specimen_type": "Specimen type",
    "gauge_length_mm": "Gauge length (mm)",
    "width_mm": "Width (mm)",
    "thickness_mm": "Thickness (mm)",
    "diameter_mm": "Diameter (mm)",
    "kt": "Kt",
    "area_mm2": "Cross-section (mm²)",
    "machine_id": "Machine",
    "load_cell": "Load cell",
    "force_verification": "Force verification (E467)",
    "load_cell_calibration": "Load-cell calibration",
    "environment": "Environment",
    "temperature_c": "Temperature (°C)",
    "humidity_pct": "Relative humidity (%)",
    "failure_criterion": "Failure criterion",
    "runout_cycles": "Run-out at (cycles)",
    "control_mode": "Control mode",
    "waveform": "Waveform",
    "frequency_hz": "Campaign cycles per second (Hz)",
    "load_frequency_hz": "Load cycles' frequency (Hz)",
    "load_cycles": "Load cycles applied",
    "load_history": "Load history (its file, SHA-256 and the turning points run)",
    "failure_location": "Failure location (as inspected)",
    "failure_mode_found": "Failure mode (as inspected)",
    "inspected_by": "Inspected by",
    "inspected_utc": "Inspected (UTC)",
    "inspection_notes": "Inspection notes",
    "load_max_n": "Largest load, measured (N)",
    "load_min_n": "Smallest load of the force phases, measured (N)",
    "load_peak_n": "Peak load, measured mean (N; of the load cycles with a waveform)",
    "load_valley_n": "Valley load, measured mean (N; of the load cycles with a waveform)",
    "load_mean_n": "Mean load, measured (N)",
    "load_amplitude_n": "Load amplitude, measured (N)",
    "r_ratio": "R ratio (valley / peak), measured",
    "stress_max_mpa": "Largest stress (MPa)",
    "stress_min_mpa": "Smallest stress (MPa)",
    "stress_mean_mpa": "Mean stress (MPa)",
    "stress_amplitude_mpa": "Stress amplitude (MPa)",
    "load_tolerance": "Load tolerance",
    "cycles_beyond_tolerance_pct": "Cycles beyond the tolerance (%)",
    "load_error_worst_n": "Largest load error (N)",
    "started_utc": "Started (UTC)",
    "ended_utc": "Ended (UTC)",
    "interruptions": "Interruptions",
    "resumes": "Resumes",
    "pauses": "Pauses",
    "paused_s": "Time paused (s)",
    "cycles_completed": "Cycles completed",
    "termination": "Termination",
    "criterion_fired": "Criterion that ended it",
    "failure_mode": "Failure mode",
    "sn_curve": "S-N curve (Miner's sum against it)",
    "miner_sum": "Miner's sum at the end",
}


def field_text(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)
