"""What ``validate`` and ``run`` say about a valid profile that is probably not what its
author meant: a switch that will break the force limit, a duration typed in the wrong
unit."""

from __future__ import annotations

from .config import CycleConfig
from .cycle import force_phase_s
from .motion import DoubleS

#: a single rest, wait, ramp or hold longer than this is worth a word (s)
LONG_S = 60.0


def _days(seconds: float) -> str:
    if seconds < 3600:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h" if seconds < 86400 else f"{seconds / 86400:.1f} days"


def duration_notes(cfg: CycleConfig, cycles: int) -> list[str]:
    """A note for each phase of the cycle longer than LONG_S (durations are seconds), for
    a campaign of ``cycles`` cycles."""
    pos, frc = cfg.position, cfg.force
    phases = {
        "references.position.rest_before_s": pos.rest_before_s,
        "references.position.rest_after_s": pos.rest_after_s,
        "references.force.wait_s": frc.wait_s,
        "references.force.ramp_up_s": frc.ramp_up_s,
        "references.force.hold_s": frc.hold_s,
        "references.force.ramp_down_s": frc.ramp_down_s,
    }
    long = {k: v for k, v in phases.items() if v > LONG_S}
    if not long:
        return []
    move = DoubleS(pos.start_m, pos.end_m, pos.v_max_m_s, pos.a_max_m_s2, pos.j_max_m_s3)
    cycle = pos.rest_before_s + 2 * move.duration_s + force_phase_s(frc) + pos.rest_after_s
    campaign = cycle * cycles
    return [
        f"{key} = {value:g} s: durations are in seconds, so a cycle lasts about "
        f"{cycle:.0f} s and {cycles} cycles take {_days(campaign)} of bench "
        f"time (did you mean {value / 1000:g} s?)"
        for key, value in long.items()
    ]
