"""Switching strategies of the hybrid supervisor: when position control hands over to
force control, and back.

A strategy is a compiled function ``(st, meas, ref, c) -> (mode, dy, dv)``: the law that
acts at this sample, and an offset of the position reference (an approach towards the
structure; 0 otherwise). It may keep what it remembers in its own entries of the
controller state. Back to position control is always the paper's rule: once the force
reference is over and ``y_d`` is back at the threshold (``ref[R.want_force]`` falls).

To add a strategy: write its function here, give it a line in :func:`supervise` and an
entry in :data:`~fatigue_bench.control.strategy_table.STRATEGIES` (its name and code);
the profile then accepts its name.
"""

from __future__ import annotations

from numba import njit

from ..plant.sensors import M_F
from .layout import MODE_FORCE, MODE_POSITION, C, R, S
from .strategy_table import STRATEGIES

CONTACT = STRATEGIES["contact"].code


@njit(cache=True)
def desired_position(st, meas, ref, c):
    """The paper's: the desired position alone decides, through the threshold
    (precomputed in ``ref[R.want_force]``)."""
    return (MODE_FORCE if ref[R.want_force] > 0.5 else MODE_POSITION), 0.0, 0.0


@njit(cache=True)
def contact(st, meas, ref, c):
    """Where the paper would switch, position control goes on and creeps towards the
    structure at the approach speed until the contact is sensed (the load cell, or
    without one the unknown-force estimate beyond static friction); force control takes
    over then, or anyway when the force ramp is due."""
    if not ref[R.want_force] > 0.5:
        st[S.approach_k] = -1.0
        st[S.contact_seen] = 0.0
        return MODE_POSITION, 0.0, 0.0
    if st[S.contact_seen] > 0.5:
        return MODE_FORCE, 0.0, 0.0
    st[S.approach_k] = 0.0 if st[S.approach_k] < 0.0 else st[S.approach_k] + 1.0
    if c[C.load_cell] > 0.5:
        seen = meas[M_F] > c[C.f_detect]
    else:
        seen = st[S.d_hat] > c[C.fs_nominal] + c[C.f_detect]
    if seen or st[S.approach_k] >= c[C.n_app]:
        st[S.contact_seen] = 1.0
        return MODE_FORCE, 0.0, 0.0
    return MODE_POSITION, c[C.v_app] * st[S.approach_k] * c[C.dt], c[C.v_app]


@njit(cache=True)
def supervise(st, meas, ref, c):
    """The strategy of ``c[C.strategy]``: ``(mode, dy, dv)`` for this sample."""
    code = c[C.strategy]
    if code == CONTACT:
        return contact(st, meas, ref, c)
    return desired_position(st, meas, ref, c)
