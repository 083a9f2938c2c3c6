"""The test record of a run (``fatigue/record.py`` names its fields): the specimen and
the machine as stated, how it was loaded and controlled, what it felt, when it ran and
how it ended. Built from the resolved profile, the per-cycle statistics of the recorded
signals, the acceptance verdict and the sessions; stated in the manifest, the summary and
the report.
"""

from __future__ import annotations

from ..fatigue import record as fields
from ..profile.schema import Profile


def _control_mode(p: Profile) -> str:
    on = ("the load cell" if p.control.force.feedback == "load-cell"
          else "the chamber pressures (Eq. 7)")  # fmt: skip
    return (f"hybrid: position control of the moves, force control of the load on {on}, "
            f"switched at {p.references.switch.threshold_m * 1e3:+.2f} mm "
            f"({p.references.switch.strategy})")  # fmt: skip


def test_record(profile: Profile, statistics: dict, verdict: dict, end: dict, done: int,
                status: str, cycle_s: float, sessions: list) -> dict:  # fmt: skip
    """The record's fields, each a value or ``"not stated"`` (units in the names)."""
    sp = profile.specimen
    return {
        **fields.specimen_fields(sp, profile.machine),
        "control_mode": _control_mode(profile),
        "waveform": fields.waveform_text(profile.references.force, profile.campaign.in_contact),
        "frequency_hz": 1.0 / cycle_s,
        "load_frequency_hz": w.frequency_hz if (w := profile.references.force.waveform) else None,
        "load_cycles": done * w.total_cycles() if w else done,
        **fields.history_fields(profile.references.force, done),
        **fields.load_fields(sp.area_mm2, statistics),
        **fields.strayed_fields(profile.acceptance, statistics, verdict, done),
        **fields.date_fields(sessions),
        **fields.end_fields(end, status, done),
        **fields.damage_fields(sp.sn_curve, statistics),
    }
