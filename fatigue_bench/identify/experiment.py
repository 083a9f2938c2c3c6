"""The identification experiment: what the bench is made to do, and what each part says.

The experiment is one reference the profile's own controller (designed on the card)
follows, so it runs on any bench a campaign runs on, with the same sessions, safety
limits and e-stop:

1. **Moves** back and forth over the free stroke at several constant speeds, and short
   slow ones from the start around the Stribeck velocity, with rests between them. Where
   the carriage slides at a steady speed the pneumatic force balances the friction (the
   friction curve: the slow moves are where static friction shows, the fast ones where
   only the Coulomb level and the viscous slope do); where it accelerates, the mass
   shows; the chamber pressures follow the valve's flow into changing volumes
   (conductance, dead volumes, leaks; the rests are where the spool sits near closed).
2. **A held-out move** at a speed the fit never sees, to validate the model on.
3. **A gentle press**: the move ends short of where the card puts the structure, the
   carriage creeps on to it in position control and, at the sensed contact, force control
   presses it with a fraction of the plateau (the structure's position and stiffness).

The moves stay :data:`CLEARANCE_M` short of the card's structure, so a structure a few
millimetres off its card is met only by the creep.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..campaign import assembly
from ..control.layout import R
from ..profile.errors import InputError
from ..profile.loader import apply_overrides
from ..profile.schema import Profile
from ..references.motion import DoubleS, reachable_velocity

#: the steady speeds of the moves, as shares of the profile's v_max (the friction curve)
SPEEDS = (0.06, 0.12, 0.25, 0.5, 1.0)
#: the slow moves (m/s, and their length, m): around the card's Stribeck velocity, where
#: the friction still remembers its static level (a longer move would take too long)
SLOW_MOVES = ((0.005, 0.02), (0.01, 0.03), (0.02, 0.04))
#: the held-out move's speed, a share of v_max that no fitted move has
VALIDATION_SPEED = 0.35
#: the moves stop this far short of the card's structure (its position is uncertain)
CLEARANCE_M = 0.02
#: rest between two moves (breakaway, the leaks with the spool near closed)
REST_S = 0.6
#: the press: its creep starts this far short of the card's structure, at this speed
PRESS_BEFORE_M = 0.004
PRESS_SPEED_M_S = 0.002
#: the press's force, a share of the profile's plateau
PRESS_SHARE = 0.4


@dataclass(frozen=True)
class Segment:
    """Samples ``start .. stop - 1`` of the experiment, and what they are for."""

    name: str
    kind: str  # "move", "slow", "validation" or "press"
    start: int
    stop: int


@dataclass(frozen=True)
class ExperimentReference:
    """What a bench backend reads of a controller's reference: its length and period."""

    n: int
    dt: float


class ExperimentController:
    """The profile's controller (designed on the card), following the experiment's rows."""

    def __init__(self, press: Profile, rows: np.ndarray):
        ctl = assembly.controller(press)
        self.config, self.bench, self.design = ctl.config, ctl.bench, ctl.design
        self.c, self.p_nom, self.st = ctl.c, ctl.p_nom, ctl.st
        self.refs = np.ascontiguousarray(rows)
        self.reference = ExperimentReference(rows.shape[0], ctl.reference.dt)
        self.learns = False

    def learn_from(self, record: np.ndarray, u_feedback: int, mode: int) -> None:
        return None


@dataclass
class Experiment:
    profile: Profile  # the profile as given
    press: Profile  # the press's settings: what the controller is built from
    controller: ExperimentController
    segments: list[Segment]

    @property
    def dt(self) -> float:
        return self.controller.reference.dt

    @property
    def n(self) -> int:
        return self.controller.reference.n

    @property
    def duration_s(self) -> float:
        return self.n * self.dt

    def of(self, kind: str) -> list[Segment]:
        return [s for s in self.segments if s.kind == kind]


def press_profile(profile: Profile) -> Profile:
    """The profile's cycle turned into a gentle press: the move ends short of the card's
    structure, the carriage creeps on to it and presses it with a share of the plateau.
    A load loop presses with its integral slowed by ``1 + K_p`` (``K_i = 2 pi f``): the
    press measures a slope, and a faster integral breaks the carriage free in steps that
    leave the stiffness unidentified on some plants (at the profile's own pole, 1 of the
    identification benchmark's 10 plants; at twice that, 5)."""
    ys = profile.bench.structure.position_m
    end = ys - PRESS_BEFORE_M
    creep_s = 2 * PRESS_BEFORE_M / PRESS_SPEED_M_S  # a structure that far beyond the card
    f = profile.control.force
    return apply_overrides(
        profile,
        {
            "references.position.end_m": end,
            "references.switch.strategy": "contact",
            "references.switch.threshold_m": end,
            "references.switch.approach_speed_m_s": PRESS_SPEED_M_S,
            "references.force.wait_s": creep_s,
            "references.force.plateau_n": PRESS_SHARE * profile.references.force.plateau_n,
            "references.force.ramp_up_s": 1.0,
            "references.force.hold_s": 0.5,
            "references.force.ramp_down_s": 1.0,
            "control.force.load_bandwidth_hz": f.load_bandwidth_hz / (1.0 + f.load_proportional),
        },
        "identify",
        assembly.CHECKS,
    )


def _moves(profile: Profile, lo: float, hi: float, dt: float, template: np.ndarray):
    """The rows and segments of the moves (fitted ones, the held-out one, the slow ones)."""
    pos = profile.references.position
    rows, segments, k = [], [], 0
    rest = int(round(REST_S / dt))

    def add(name: str, kind: str, q0: float, q1: float, v: float) -> None:
        nonlocal k
        move = DoubleS(q0, q1, v, pos.a_max_m_s2, min(pos.j_max_m_s3, pos.a_max_m_s2**2 / v))
        t = np.arange(int(np.ceil(move.duration_s / dt)) + rest) * dt
        y, vel, acc, jerk = move.sample(t)
        block = np.repeat(template[None, :], t.size, axis=0)
        block[:, R.y_d], block[:, R.v_d], block[:, R.a_d], block[:, R.j_d] = y, vel, acc, jerk
        rows.append(block)
        segments.append(Segment(name, kind, k, k + t.size))
        k += t.size

    top = min(pos.v_max_m_s, reachable_velocity(hi - lo, pos.a_max_m_s2, pos.j_max_m_s3))
    for share in SPEEDS:
        v = share * top
        add(f"forward at {v * 1e3:.0f} mm/s", "move", lo, hi, v)
        add(f"backward at {v * 1e3:.0f} mm/s", "move", hi, lo, v)
    v = VALIDATION_SPEED * top
    add(f"held-out forward at {v * 1e3:.0f} mm/s", "validation", lo, hi, v)
    add(f"held-out backward at {v * 1e3:.0f} mm/s", "validation", hi, lo, v)
    for v, length in SLOW_MOVES:
        add(f"slow forward at {v * 1e3:.0f} mm/s", "slow", lo, lo + length, v)
        add(f"slow backward at {v * 1e3:.0f} mm/s", "slow", lo + length, lo, v)
    return rows, segments, k


def build_experiment(profile: Profile) -> Experiment:
    """The experiment for ``profile``'s bench (its card), refused with the reason when it
    would leave the stroke or pass a safety limit."""
    card, safety = profile.bench, profile.safety
    lo = profile.references.position.start_m
    hi = min(card.structure.position_m - CLEARANCE_M, safety.position_max_m - CLEARANCE_M)
    _refuse_unsafe(profile, lo, hi)
    press = press_profile(profile)
    ctl = assembly.controller(press)
    dt = ctl.reference.dt
    template = ctl.refs[0].copy()  # at rest at the start, in position control
    template[R.want_force] = 0.0
    template[R.fdot_d] = template[R.fdot_lead] = template[R.u_ff] = 0.0
    rows, segments, k = _moves(profile, lo, hi, dt, template)
    rows.append(ctl.refs)
    segments.append(Segment("gentle press", "press", k, k + ctl.refs.shape[0]))
    return Experiment(profile, press, ExperimentController(press, np.concatenate(rows)), segments)


def _refuse_unsafe(profile: Profile, lo: float, hi: float) -> None:
    card, safety = profile.bench, profile.safety
    half = card.stroke_m / 2
    problems = []
    if hi - lo < 0.05:
        problems.append(
            f"the free stroke between the start ({lo * 1e3:+.1f} mm) and {CLEARANCE_M * 1e3:g} "
            f"mm short of the structure or the safety limit ({hi * 1e3:+.1f} mm) is under 50 "
            "mm: too short for the moves"
        )
    if not (-half < lo < half and safety.position_min_m < lo < safety.position_max_m):
        problems.append(f"the start {lo} m is outside the stroke or the safety limits")
    press = PRESS_SHARE * profile.references.force.plateau_n
    if press >= safety.max_contact_force_n:
        problems.append(
            f"the press's {press:g} N is not below safety.max_contact_force_n "
            f"({safety.max_contact_force_n:g} N)"
        )
    if problems:
        raise InputError.single(
            "identify", "the experiment would not be safe: " + "; ".join(problems) + "."
        )
