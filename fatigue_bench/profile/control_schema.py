"""The controller's settings: the position law (the paper's Eq. 13-15), the force law
(Eq. 16, or the load loop on the load cell), the observer and cycle-to-cycle learning
(``docs/bench.md`` section 4)."""

from __future__ import annotations

from typing import Literal

from .fields import Section, _f


class PositionControl(Section):
    """Position tracking law (paper Eq. 13-15): cancellation loop plus error dynamics."""

    bandwidth_hz: float = _f(8.0, "Natural frequency of the designed error dynamics", gt=0, le=200)
    polynomial: Literal["triple", "butterworth"] = _f(
        "triple", "Error polynomial: (s+w)^3 or third-order Butterworth at w"
    )
    design_position_m: float = _f(
        0.0, "Position of the linearisation (mid-stroke by default)", ge=-5, le=5
    )
    transfer_bandwidth_hz: float = _f(
        3.0,
        "After a switch into position control, the reference re-joins y_d at this rate",
        gt=0,
        le=200,
    )
    governor: bool = _f(
        True,
        "Where the law's command would pass 98 % of the valve's range, the reference it "
        "tracks gives way (it re-joins y_d on the transfer polynomial): the carriage is "
        "never driven against the valve's stop, and the position error shows the cost "
        "(false: the paper's law, clipped at the stop)",
    )
    in_position_m: float = _f(
        0.0,
        "While the reference rests, a position error within this window is none and the "
        "net pneumatic push is taken to zero: the law stops pushing the stuck carriage "
        "towards a breakaway that would slip it past, and static friction holds it with "
        "its whole margin while the chambers drift (0: off, the paper's law)",
        ge=0,
        le=0.01,
    )


class ForceControl(Section):
    """Force tracking law (paper Eq. 16) with gains scheduled along the force reference."""

    bandwidth_hz: float = _f(30.0, "Closed-loop pole of the force error", gt=0, le=500)
    feedback: Literal["pressures", "load-cell"] = _f(
        "pressures",
        "pressures: the paper's Eq. 16 (the pressure-estimated force follows F_d); load-cell: "
        "an outer loop on the measured load around it (the specimen's load follows F_d)",
    )
    load_bandwidth_hz: float = _f(
        2.0, "load-cell feedback: the load loop's slow pole (integral action)", gt=0, le=50
    )
    load_proportional: float = _f(
        0.3, "load-cell feedback: proportional gain on the load error", ge=0, le=10
    )
    load_damping_n_s_m: float = _f(
        1000.0,
        "load-cell feedback: damping injected on the carriage's velocity error",
        ge=0,
        le=1e5,
    )
    follow_stiffness: bool = _f(
        False,
        "load-cell feedback: after each cycle, the load loop takes the specimen's stiffness "
        "measured from that cycle's load-displacement slope (stiffness_n_mm) in place of "
        "the card's, where it enters the law (the velocity a load ramp asks, dF_d/dt / k_s)",
    )


class Observer(Section):
    """Velocity, acceleration and friction-force estimator from sensed signals only."""

    bandwidth_hz: float = _f(
        12.0, "Triple pole of the position/velocity/unknown-force observer", gt=0, le=400
    )
    pressure_filter_hz: float = _f(
        20.0, "Correction bandwidth of the model-based pressure filter", gt=0, le=400
    )
    approach_pressure_filter_hz: float | None = _f(
        None,
        "Correction bandwidth of the pressure filter while the carriage creeps on to the "
        "structure (the soft-landing and contact approaches): the chambers' model then "
        "carries the estimate and the transducers' noise stays out of the creep's force "
        "(0: the model alone; null: pressure_filter_hz)",
        ge=0,
        le=400,
    )


class Learning(Section):
    """Cycle-to-cycle learning: a feed-forward that absorbs the feedback's repeatable work."""

    enabled: bool = _f(False, "Learn a feed-forward from cycle to cycle (position and force)")
    gain: float = _f(
        0.5, "Share of the last cycle's feedback effort added to the feed-forward", gt=0, le=1
    )
    filter_hz: float = _f(10.0, "Zero-phase low-pass of the update (keeps noise out)", gt=0, le=200)
    prime_cycles: int = _f(
        0,
        "Before the first cycle, learn offline on this many cycles of the design model "
        "(bench:, its sensors without noise): the bench's first cycle starts from what the "
        "model taught instead of from nothing (0: the first cycle learns from scratch)",
        ge=0,
        le=1000,
    )


class Control(Section):
    """Sampling and controller design choices (``docs/bench.md`` section 4)."""

    sample_period_s: float = _f(
        1.0e-3, "Control period (the controller runs once per period)", gt=0, le=1
    )
    substeps: int = _f(
        1,
        "RK4 steps of the plant per control period in free motion (contacts, stick and "
        "slip and the pressure equations choose finer steps of their own)",
        ge=1,
        le=1000,
    )
    bumpless_s: float = _f(
        0.03, "Time constant of the bumpless-transfer offset after a switch", gt=0, le=10
    )
    position: PositionControl = PositionControl()
    force: ForceControl = ForceControl()
    observer: Observer = Observer()
    learning: Learning = Learning()
