"""A test that stays in contact, measured a segment at a time.

The controller step runs the load cycles on from the sensed contact of the first cycle
to the release in the last; the campaign's cycles are windows on it (the first: the
landing and a segment; between: a segment; the last: a segment and the release). Each
window is measured on the load cycles it holds whole, found from the load phase's clock
the record keeps (``load_k``, samples since the contact): a load cycle a window's edge
cuts is applied but measured in neither window (one a segment). The statistics a window
cannot have (the landing's, the move's static errors, a switch) are NaN in the others,
and not judged there (``spec.statistics.NOT_IN_PART``).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..control.record import K
from ..references.cycle import CycleReference, load_cycles_range, load_phase_samples
from ..spec.statistics import NOT_IN_PART
from .statistics import Measuring, load_cycle_statistics

#: the windows (``in_contact_part``): the landing's, one between, the release's
FIRST, BETWEEN, LAST = 1, 2, 3


def part_of(cycle: int, cycles: int) -> int:
    return FIRST if cycle == 1 else LAST if cycle >= cycles else BETWEEN


def window(rec: np.ndarray, force, dt: float, total: int) -> tuple[int, int, float] | None:
    """The load cycles the record holds whole: ``(first, count, t_first_s)``, the time of
    the first one's starting peak in the record; None before the load phase."""
    clock = rec[:, K.load_k]
    on = np.flatnonzero(clock >= 0.0)  # the release ends the clock (-1)
    if not on.size:
        return None
    up, hold, _, period = load_phase_samples(force, dt)
    k_last, j_lo, j_last = int(on[-1]), float(clock[on[0]]), float(clock[on[-1]])
    first = max(math.ceil((j_lo + period / 4 - up - hold) / period), 0)
    end = min(math.floor((j_last - period / 4 - up - hold) / period), total)
    if end <= first:
        return None
    return first, end - first, (k_last - (j_last - up - hold - first * period)) * dt


def segment_statistics(stats: dict, rec: np.ndarray, ref: CycleReference, m: Measuring,
                       force, part: int, total: int) -> dict:  # fmt: skip
    """``stats`` of a window of a test in contact: the load cycles' measured on those it
    holds whole, the statistics its part cannot have NaN."""
    out = dict(stats, in_contact_part=float(part))
    if part == LAST:  # its one switch is back to position control
        out["t_switch_position_s"] = stats["t_switch_force_s"]
    for name in NOT_IN_PART[part]:
        out[name] = float("nan")
    w = window(rec, force, ref.dt, total)
    if w is None:
        return out | load_cycle_statistics(rec, replace(ref, cycles=None), m)  # NaN
    first, count, t_first = w
    cycles = load_cycles_range(force, first, count)
    seg = replace(ref, cycles=cycles, t_cycles_s=t_first)
    out |= load_cycle_statistics(rec, seg, replace(m, targets=cycles), 0.0)
    return out
