"""The whole cycle schedule: rest, forward move, force phase, backward move, rest.

Everything is sampled once per control period; the cycle is the same every time,
so the arrays are computed once per campaign.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..plant.params import BenchParams
from .config import CycleConfig
from .motion import DoubleS
from .waveform import load_cycles


@dataclass(frozen=True)
class LoadCycles:
    """The load cycles of a force phase: their shape and rate, their peaks (``n + 1``) and
    valleys (``n``), in N above the baseline, and the block each load cycle belongs to
    (a block programme's index; 0 throughout at constant amplitude). Load cycle ``i``
    runs from peak ``i`` to valley ``i`` and peak ``i + 1``: its block's peak is
    ``peaks[i + 1]``."""

    shape: str
    frequency_hz: float
    peaks: np.ndarray
    valleys: np.ndarray
    edge_s: float | None = None
    block: np.ndarray | None = None
    #: the load cycles each block's run is given before its settled misses count
    settle: int = 0
    #: the range the misses are in % of (None: each load cycle's block's own)
    span_n: float | None = None
    #: a history's: the S-N exponent its rainflow damage is compared at (else None)
    damage_exponent: float | None = None

    def __post_init__(self):
        if self.block is None:
            object.__setattr__(self, "block", np.zeros(len(self.valleys), dtype=int))

    @property
    def n_blocks(self) -> int:
        return int(self.block.max()) + 1 if self.block.size else 0

    def index_in_block(self) -> np.ndarray:
        """Each load cycle's count within its block's run (0 at a block's first)."""
        start = np.flatnonzero(np.r_[True, self.block[1:] != self.block[:-1]])
        runs = np.diff(np.r_[start, self.block.size])
        return np.arange(self.block.size) - np.repeat(start, runs)

    @property
    def n(self) -> int:
        return len(self.valleys)

    @property
    def duration_s(self) -> float:
        return self.n / self.frequency_hz


def force_profile(
    t_s: np.ndarray,
    base_n: float,
    plateau_n: float,
    wait_s: float,
    ramp_up_s: float,
    hold_s: float,
    ramp_down_s: float,
    cycles: LoadCycles | None = None,
) -> np.ndarray:
    """Desired force (N) at ``t_s`` seconds after the switch to force control: the wait,
    the ramp up, the hold at the plateau, the load ``cycles`` if any (from the first
    peak to the last), the ramp down."""
    t1 = wait_s
    t2 = t1 + ramp_up_s
    t3 = t2 + hold_s
    if cycles is None:
        t4 = t3 + ramp_down_s
        return base_n + np.interp(t_s, [0.0, t1, t2, t3, t4], [0.0, 0.0, plateau_n, plateau_n, 0.0])
    first, last = float(cycles.peaks[0]), float(cycles.peaks[-1])
    t_end = t3 + cycles.duration_s
    t = np.asarray(t_s, dtype=float)
    f = np.interp(t, [0.0, t1, t2, t3], [0.0, 0.0, first, first])
    during = (t >= t3) & (t <= t_end)
    f[during] = load_cycles(t[during] - t3, cycles.shape, cycles.frequency_hz, cycles.peaks,
                            cycles.valleys, cycles.edge_s)  # fmt: skip
    after = t > t_end
    f[after] = np.interp(t[after], [t_end, t_end + ramp_down_s], [last, 0.0])
    return base_n + f


def force_phase_s(force) -> float:
    """How long a profile's force phase lasts (s): the wait, the ramps, the hold and the
    load cycles."""
    waves = force.waveform.duration_s() if force.waveform is not None else 0.0
    return force.wait_s + force.ramp_up_s + force.hold_s + waves + force.ramp_down_s


def load_phase_samples(force, dt: float) -> tuple[int, int, int, float]:
    """The load phase in control periods, as the controller step counts it from the
    sensed contact: the ramp up, the hold, the ramp down, and a load cycle (not whole)."""
    w = force.waveform
    period = 1.0 / (w.frequency_hz * dt) if w is not None else float("nan")
    return (max(1, round(force.ramp_up_s / dt)), round(force.hold_s / dt),
            max(1, round(force.ramp_down_s / dt)), period)  # fmt: skip


def load_cycles_range(force, first: int, count: int) -> LoadCycles:
    """Load cycles ``first`` .. ``first + count - 1`` of a test that stays in contact (its
    load cycles counted from the landing on, every segment the same programme)."""
    one = load_cycles_of(force)
    i = first + np.arange(count)
    block = one.block[i % one.n]
    level_p = one.peaks[1:][i % one.n]
    before = force.plateau_n if first == 0 else one.peaks[1:][(first - 1) % one.n]
    return replace(one, peaks=np.r_[before, level_p], valleys=one.valleys[i % one.n],
                   block=block)  # fmt: skip


def load_cycles_of(force, approach: int = 0) -> LoadCycles | None:
    """The load cycles a profile's force phase asks for, at their targets (or None), in
    approach ``approach`` (0, 1, ...: a history runs its next turning points in each)."""
    w = force.waveform
    if w is None:
        return None
    if w.history is not None:
        seg = np.array(w.history.segment(approach))
        p = w.history.points_n
        return LoadCycles(w.shape, w.frequency_hz, np.r_[force.plateau_n, seg[1::2]], seg[0::2],
                          w.edge_s, span_n=max(p) - min(p),
                          damage_exponent=w.history.damage_exponent)  # fmt: skip
    levels = w.levels(force.plateau_n)
    block = np.tile(np.repeat(np.arange(len(levels)), [n for n, _, _ in levels]), w.repeat)
    peak = np.array([p for _, p, _ in levels])[block]
    valley = np.array([v for _, _, v in levels])[block]
    return LoadCycles(w.shape, w.frequency_hz, np.r_[force.plateau_n, peak], valley, w.edge_s,
                      block, w.compensation.settle_cycles)  # fmt: skip


@dataclass(frozen=True)
class CycleReference:
    """One cycle of references, one entry a control period (arrays of shape (n,)).

    ``want_force`` is the paper's supervisor decision precomputed from the
    desired position: force control from the sample where ``y_d`` reaches the
    threshold on the forward move until, the force back at the baseline, ``y_d``
    is at or below it on the backward move (or, with ``release: force-end``, until
    the force reference's last sample).
    """

    dt: float
    t: np.ndarray
    y_d: np.ndarray
    v_d: np.ndarray
    a_d: np.ndarray
    j_d: np.ndarray
    f_d: np.ndarray
    want_force: np.ndarray
    base_n: float
    k_switch_force: int
    k_force_end: int
    k_switch_position: int
    k_forward: tuple[int, int]
    k_backward: tuple[int, int]
    k_ramp_offset: int  # samples from the switch to the start of the force ramp
    ramp_up_s: float
    #: the load cycles of the force phase (None: the paper's plateau), and the instant
    #: they begin (s into the cycle)
    cycles: LoadCycles | None = None
    t_cycles_s: float = float("nan")

    @property
    def n(self) -> int:
        return self.t.size

    @property
    def duration_s(self) -> float:
        return self.n * self.dt


def _motion(fwd: DoubleS, bwd: DoubleS, t: np.ndarray, t0_fwd: float, t0_bwd: float):
    """``(y_d, v_d, a_d, j_d)`` over the cycle: the forward move from ``t0_fwd``, the
    backward one from ``t0_bwd`` (each at rest before and after)."""
    forward, backward = fwd.sample(t - t0_fwd), bwd.sample(t - t0_bwd)
    back = t >= t0_bwd - 1e-12
    return tuple(np.where(back, b, f) for f, b in zip(forward, backward, strict=True))


def build_cycle(cfg: CycleConfig, bp: BenchParams) -> CycleReference:
    """Sample the references of one cycle at its control period (``bp``: the bench's card,
    for the force baseline)."""
    dt = cfg.dt
    pos, frc = cfg.position, cfg.force
    thr = cfg.switch.threshold_m
    fwd = DoubleS(pos.start_m, pos.end_m, pos.v_max_m_s, pos.a_max_m_s2, pos.j_max_m_s3)
    bwd = DoubleS(pos.end_m, pos.start_m, pos.v_max_m_s, pos.a_max_m_s2, pos.j_max_m_s3)
    t_move = fwd.duration_s
    # the instant the desired position reaches the threshold on the forward move
    k_fwd0 = int(round(pos.rest_before_s / dt))
    k_fwd1 = k_fwd0 + int(np.ceil(t_move / dt))
    y_fwd = fwd.sample(np.arange(k_fwd0, k_fwd1 + 1) * dt - pos.rest_before_s)[0]
    k_sw = k_fwd0 + int(np.argmax(y_fwd >= thr - 1e-12))
    cycles = load_cycles_of(frc)
    k_fend = k_sw + int(round(force_phase_s(frc) / dt))
    k_bwd0 = max(k_fend, k_fwd1)
    k_bwd1 = k_bwd0 + int(np.ceil(t_move / dt))
    n = k_bwd1 + int(round(pos.rest_after_s / dt)) + 1
    t = np.arange(n) * dt
    y, v, a, j = _motion(fwd, bwd, t, pos.rest_before_s, k_bwd0 * dt)
    base = bp.stop_area_m2 * bp.atmospheric_pressure_pa
    f_d = np.full(n, base)
    ks = np.arange(k_sw, k_fend + 1)
    f_d[ks] = force_profile((ks - k_sw) * dt, base, frc.plateau_n, frc.wait_s, frc.ramp_up_s,
                            frc.hold_s, frc.ramp_down_s, cycles)  # fmt: skip
    want = np.zeros(n, dtype=bool)
    if cfg.switch.release == "force-end":
        # position control from the sample after the force reference's end: the backward
        # move starts there, from rest, on a carriage still at the structure
        k_back = k_fend + 1
    else:
        k_back = int(np.argmax((np.arange(n) > k_fend) & (y <= thr + 1e-12)))
    want[k_sw:k_back] = True
    return CycleReference(
        dt,
        t,
        y,
        v,
        a,
        j,
        f_d,
        want,
        base,
        k_sw,
        k_fend,
        k_back,
        (k_fwd0, k_fwd1),
        (k_bwd0, k_bwd1),
        int(round(frc.wait_s / dt)),
        frc.ramp_up_s,
        cycles,
        k_sw * dt + frc.wait_s + frc.ramp_up_s + frc.hold_s,
    )


def _part(ref: CycleReference, lo: int, hi: int, **changes) -> CycleReference:
    """Samples ``lo:hi`` of ``ref`` as a cycle of their own (``changes``: its indices)."""
    cut = {k: getattr(ref, k)[lo:hi].copy() for k in ("y_d", "v_d", "a_d", "j_d", "f_d",
                                                      "want_force")}  # fmt: skip
    n = hi - lo
    return replace(ref, t=np.arange(n) * ref.dt, **cut, **changes)


def in_contact_parts(cfg: CycleConfig, bp: BenchParams
                     ) -> tuple[CycleReference, CycleReference, CycleReference]:  # fmt: skip
    """The three cycles of a test that stays in contact: the first (the rest, the move,
    the landing, the ramp, the hold and a segment of load cycles, in contact at its end),
    one between (a segment, the carriage held at the end of the move, force control
    throughout) and the last (a segment, the ramp down, the move back, the rest). A
    segment lasts the waveform's load cycles of one approach; the load cycles themselves
    run on in the controller step, from the sensed contact of the first cycle on."""
    whole = build_cycle(cfg, bp)
    dt, frc = cfg.dt, cfg.force
    seg = int(round(frc.waveform.duration_s() / dt))
    k_waves = whole.k_switch_force + int(round((frc.wait_s + frc.ramp_up_s + frc.hold_s) / dt))
    never = (-1, -1)  # no move in this part
    first = _part(whole, 0, k_waves + seg, k_backward=never, k_force_end=k_waves + seg,
                  k_switch_position=k_waves + seg)  # fmt: skip
    first.want_force[whole.k_switch_force :] = True
    middle = _part(whole, k_waves, k_waves + seg, k_forward=never, k_backward=never,
                   k_switch_force=0, k_force_end=seg, k_switch_position=seg, k_ramp_offset=0,
                   t_cycles_s=0.0)  # fmt: skip
    middle.want_force[:] = True
    kb0, kb1 = whole.k_backward
    last = _part(whole, k_waves, whole.n, k_forward=never, k_backward=(kb0 - k_waves,
                 kb1 - k_waves), k_switch_force=0, k_force_end=whole.k_force_end - k_waves,
                 k_switch_position=whole.k_switch_position - k_waves, k_ramp_offset=0,
                 t_cycles_s=0.0)  # fmt: skip
    return first, middle, last
