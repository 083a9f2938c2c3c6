"""The test record of a run, in the shape the fatigue-test standards name its fields
(ASTM E466 / E468, ISO 1099): the specimen, how it was loaded, what it felt, how long
it lasted and why the test ended. Built from the resolved profile and the per-cycle
statistics of the recorded signals; stated in the manifest, the summary and the report.
"""

from __future__ import annotations

import math

from ..profile.schema import Profile

NOT_STATED = "not stated"


def _mean(statistics: dict, name: str) -> float | None:
    v = (statistics.get(name) or {}).get("mean")
    return v if v is not None and math.isfinite(v) else None


def _control_mode(p: Profile) -> str:
    on = ("the load cell" if p.control.force.feedback == "load-cell"
          else "the chamber pressures (Eq. 7)")  # fmt: skip
    return (f"hybrid: position control of the moves, force control of the load on {on}, "
            f"switched at {p.references.switch.threshold_m * 1e3:+.2f} mm "
            f"({p.references.switch.strategy})")  # fmt: skip


def _waveform(p: Profile) -> str:
    f = p.references.force
    return (f"a trapezoidal load between position moves: ramp up {f.ramp_up_s:g} s, hold "
            f"{f.plateau_n:g} N for {f.hold_s:g} s, ramp down {f.ramp_down_s:g} s")  # fmt: skip


def _termination(end: dict, status: str) -> tuple[str, str]:
    """(failure | run-out | limit | interrupt | completed | aborted, the criterion fired)."""
    how = end.get("how", status)
    word = {"specimen-failure": "failure", "run-out": "run-out", "limit-stop": "limit",
            "interrupted": "interrupt"}.get(how, how)  # fmt: skip
    return word, str(end.get("reason") or "")


def test_record(profile: Profile, statistics: dict, end: dict, done: int, status: str,
                cycle_s: float) -> dict:  # fmt: skip
    """The record's fields, each a value or ``"not stated"`` (units in the names)."""
    sp = profile.specimen
    amp, mean = _mean(statistics, "load_amplitude_n"), _mean(statistics, "load_mean_n")
    peak = _mean(statistics, "force_peak_n")
    area = sp.area_mm2
    how, fired = _termination(end, status)
    record = {
        "specimen_id": sp.id or NOT_STATED,
        "material": sp.material or NOT_STATED,
        "area_mm2": area if area is not None else NOT_STATED,
        "environment": sp.environment or NOT_STATED,
        "failure_criterion": sp.failure_criterion or NOT_STATED,
        "runout_cycles": sp.runout_cycles if sp.runout_cycles is not None else NOT_STATED,
        "control_mode": _control_mode(profile),
        "waveform": _waveform(profile),
        "frequency_hz": 1.0 / cycle_s,
        "load_peak_n": peak,
        "load_mean_n": mean,
        "load_amplitude_n": amp,
        "r_ratio": _mean(statistics, "load_r_ratio"),
        "stress_mean_mpa": mean / area if area and mean is not None else None,
        "stress_amplitude_mpa": amp / area if area and amp is not None else None,
        "cycles_completed": done,
        "termination": how,
        "criterion_fired": fired,
    }
    return record


#: how the report and the terminal label each field
LABELS = {
    "specimen_id": "Specimen",
    "material": "Material",
    "area_mm2": "Cross-section (mm²)",
    "environment": "Environment",
    "failure_criterion": "Failure criterion",
    "runout_cycles": "Run-out at (cycles)",
    "control_mode": "Control mode",
    "waveform": "Waveform",
    "frequency_hz": "Frequency (Hz)",
    "load_peak_n": "Peak load, measured (N)",
    "load_mean_n": "Mean load, measured (N)",
    "load_amplitude_n": "Load amplitude, measured (N)",
    "r_ratio": "R ratio (valley / peak), measured",
    "stress_mean_mpa": "Mean stress (MPa)",
    "stress_amplitude_mpa": "Stress amplitude (MPa)",
    "cycles_completed": "Cycles completed",
    "termination": "Termination",
    "criterion_fired": "Criterion that ended it",
}


def field_text(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)
