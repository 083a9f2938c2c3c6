"""Switching strategies of the hybrid supervisor: when position control hands over to
force control, and back.

A strategy is a compiled function ``(st, meas, ref, c) -> (mode, dy, dv)``: the law that
acts at this sample, and an offset of the position reference (an approach towards the
structure; 0 otherwise). It may keep what it remembers in its own entries of the
controller state. Back to position control is the reference's decision for every
strategy (``ref[R.want_force]`` falls): the paper's rule, once the force reference is
over and ``y_d`` is back at the threshold, or ``release: force-end``, at the force
reference's end (:func:`fatigue_bench.references.cycle.build_cycle`).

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
SOFT_LANDING = STRATEGIES["soft-landing"].code


@njit(cache=True, forceinline=True)
def desired_position(st, meas, ref, c):
    """The paper's: the desired position alone decides, through the threshold
    (precomputed in ``ref[R.want_force]``)."""
    return (MODE_FORCE if ref[R.want_force] > 0.5 else MODE_POSITION), 0.0, 0.0


@njit(cache=True, forceinline=True)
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


@njit(cache=True, forceinline=True)
def soft_landing(st, meas, ref, c):
    """Creep on to the structure in position control, and at the sensed contact (the load
    cell) start the load phase: its reference begins at the load sensed then (no step in
    the load), so that the landing may take any time within the wait; force control takes
    over anyway when the wait is over.

    The creep's reference never runs more than ``approach_lead_m`` ahead of the carriage:
    stuck on static friction, the position loop then pushes with a bounded error that grows
    its force slowly, and at breakaway it has no accumulated error to catch up, which is
    what makes a creep slip at several times its speed on to the structure.

    Nor does it stay behind a carriage that came to rest beyond the move's end pushed by
    less than the card's sliding friction: that push cannot take the carriage on, and
    pulling it back (at the creep's speed, the lag's length) only deepens what the creep
    must then build up at its slow rate before the carriage breaks away (0.2 mm past the
    end, 0.4 s of pulling back took a push from 29 N to -12 N, and the creep ran out of
    its wait). Above the sliding friction the pull-back stays: it keeps a carriage that
    stopped near breakaway from slipping on at once."""
    if not ref[R.want_force] > 0.5:
        st[S.approach_k] = st[S.load_k] = -1.0
        st[S.contact_seen] = st[S.approach_dy] = st[S.v_still] = 0.0
        return MODE_POSITION, 0.0, 0.0
    if st[S.contact_seen] > 0.5:
        st[S.load_k] += 1.0
        return MODE_FORCE, 0.0, 0.0
    st[S.approach_k] = 0.0 if st[S.approach_k] < 0.0 else st[S.approach_k] + 1.0
    if meas[M_F] > c[C.f_detect] or st[S.approach_k] >= c[C.n_app]:
        st[S.contact_seen] = 1.0
        st[S.load_k] = 0.0
        f = meas[M_F]
        st[S.f_start] = f if f == f else c[C.pf_base]
        return MODE_FORCE, 0.0, 0.0
    old = st[S.approach_dy]
    dy = min(old + c[C.v_app] * c[C.dt], st[S.y_hat] + c[C.app_lead] - ref[R.y_d])
    st[S.v_still] += c[C.k_still] * (st[S.v_hat] - st[S.v_still])
    behind = st[S.y_hat] - c[C.app_lead] - ref[R.y_d]  # the reference a lead behind it
    if (
        dy < behind
        and ref[R.v_d] == 0.0
        and ref[R.a_d] == 0.0
        and abs(st[S.v_still]) < 0.5 * c[C.v_app]
        and st[S.f_prev] < c[C.l_fc]
    ):
        dy = behind
        st[S.approach_dy] = dy
        return MODE_POSITION, dy, c[C.v_app]  # the reference moves on at the creep's speed
    dy = max(dy, 0.0)
    st[S.approach_dy] = dy
    return MODE_POSITION, dy, (dy - old) / c[C.dt]


@njit(cache=True, forceinline=True)
def supervise(st, meas, ref, c):
    """The strategy of ``c[C.strategy]``: ``(mode, dy, dv)`` for this sample."""
    code = c[C.strategy]
    if code == CONTACT:
        return contact(st, meas, ref, c)
    if code == SOFT_LANDING:
        return soft_landing(st, meas, ref, c)
    return desired_position(st, meas, ref, c)
