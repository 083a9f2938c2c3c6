"""The model's parameters fitted to a recorded experiment, each with its 95 % interval.

Three groups, each on the equation that holds it, evaluated by the plant model itself
(``plant/recorded.py``):

* **the carriage** (mass, viscous, Coulomb and static friction): Newton's law along the
  moves, ``M a + f_v v + sign(v) F_dry(v) = F_pneumatic``, linear in the four parameters at
  the card's Stribeck velocity: linear least squares on the sliding samples of the moves,
  then static friction alone on the slow moves (near the Stribeck velocity);
* **the valve and chambers** (conductance, leaks, dead volumes): the chamber equations'
  pressure rates against the measured ones, nonlinear least squares (``scipy.optimize.
  least_squares``) in the logarithms of the parameters;
* **the structure** (position, stiffness, damping): the load cell against position and
  speed while pressed, ``F = k_s (y - y_s) + c_s v``, linear.

Intervals are delete-one-block jackknife intervals over the experiment's parts (each move,
or a tenth of the press): they hold the scatter from part to part that the noise alone
would not show. A parameter whose interval is wider than :data:`IDENTIFIABLE_REL` of its
value, or that the data leave free, is **not identifiable** from this experiment: it keeps
the card's value and the others are fitted again with it fixed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from ..plant.params import BenchParams
from ..plant.recorded import chamber_rates_along, friction_regressors, pneumatic_force_along
from .experiment import Experiment
from .signals import Signals

#: an interval wider than this share of the value (each side) is not an identification
IDENTIFIABLE_REL = 0.25
#: sliding samples: at least this fast (m/s); slower, the carriage may stick
MIN_SPEED_M_S = 0.004
#: the press's samples: a load at least this far above the load cell's noise (N)
MIN_LOAD_N = 10.0


@dataclass(frozen=True)
class Parameter:
    key: str  # its path under bench: in a profile
    field: str  # its name in BenchParams
    unit: str
    group: str  # "carriage", "valve" or "structure"


PARAMETERS = (
    Parameter("mass_kg", "mass_kg", "kg", "carriage"),
    Parameter("friction.viscous_n_s_m", "viscous_n_s_m", "N s/m", "carriage"),
    Parameter("friction.coulomb_n", "coulomb_n", "N", "carriage"),
    Parameter("friction.static_n", "static_n", "N", "carriage"),
    Parameter("valve.c_max_m3_s_pa", "c_max_m3_s_pa", "m3/(s Pa)", "valve"),
    Parameter("valve.c_leak_in_m3_s_pa", "c_leak_in_m3_s_pa", "m3/(s Pa)", "valve"),
    Parameter("valve.c_leak_out_m3_s_pa", "c_leak_out_m3_s_pa", "m3/(s Pa)", "valve"),
    Parameter("dead_volume_p_m3", "dead_volume_p_m3", "m3", "valve"),
    Parameter("dead_volume_n_m3", "dead_volume_n_m3", "m3", "valve"),
    Parameter("structure.position_m", "structure_position_m", "m", "structure"),
    Parameter("structure.stiffness_n_m", "structure_stiffness_n_m", "N/m", "structure"),
    Parameter("structure.damping_n_s_m", "structure_damping_n_s_m", "N s/m", "structure"),
)


@dataclass(frozen=True)
class Estimate:
    parameter: Parameter
    prior: float  # the card's value
    estimate: float  # what the card becomes (the prior where not identifiable)
    low: float
    high: float
    identifiable: bool
    note: str = ""


@dataclass(frozen=True)
class Fit:
    estimates: list[Estimate]
    converged: bool
    message: str
    residuals: dict[str, float]  # RMS residual of each equation (its unit)

    def card(self, prior: BenchParams) -> BenchParams:
        return prior.with_(**{e.parameter.field: e.estimate for e in self.estimates})


# --- the jackknife -------------------------------------------------------------------
def jackknife(
    solve: Callable[[np.ndarray], np.ndarray], blocks: list[np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``solve(rows) -> theta`` on all rows, then without each block in turn: the
    estimate, and its 95 % interval (Student's t on the jackknife's standard error)."""
    every = np.concatenate(blocks)
    theta = solve(every)
    leave = np.array([solve(np.setdiff1d(every, b, assume_unique=True)) for b in blocks])
    g = len(blocks)
    se = np.sqrt((g - 1) / g * ((leave - leave.mean(axis=0)) ** 2).sum(axis=0))
    t = stats.t.ppf(0.975, g - 1)
    return theta, theta - t * se, theta + t * se


def _edges_off(seg_rows: np.ndarray, half: int) -> np.ndarray:
    return seg_rows[half:-half] if seg_rows.size > 2 * half else seg_rows[:0]


def _runs_edges_off(rows: np.ndarray, half: int) -> np.ndarray:
    """``rows`` (sorted) with the filter's edges off each run of consecutive samples: a
    press that touches, leaves and touches again has an edge at every touch."""
    runs = np.split(rows, np.flatnonzero(np.diff(rows) > 1) + 1)
    return np.concatenate([_edges_off(r, half) for r in runs]) if rows.size else rows


def move_blocks(ex: Experiment, sig: Signals, keep: np.ndarray, kind: str = "move"):
    """The samples of each move (``keep``-ed, the filter's edges off)."""
    out = []
    for s in ex.of(kind):
        rows = _edges_off(np.arange(s.start, s.stop), sig.half)
        out.append(rows[keep[rows]])
    return [b for b in out if b.size]


# --- the carriage ----------------------------------------------------------------------
def carriage_columns(sig: Signals, card: BenchParams) -> tuple[np.ndarray, np.ndarray]:
    """The regressors of ``[M, f_v, F_c, F_s]`` and the pneumatic force they balance."""
    p = card.to_array()
    fp = np.empty(sig.n)
    pneumatic_force_along(sig.pp, sig.pn, p, fp)
    phi_c, phi_s = friction_regressors(sig.v, p)
    sgn = np.sign(sig.v)
    return np.column_stack([sig.a, sig.v, sgn * phi_c, sgn * phi_s]), fp


def sliding(sig: Signals, ex: Experiment) -> np.ndarray:
    """Samples where the carriage slides freely (no contact, away from a reversal)."""
    ok = np.abs(sig.v) > MIN_SPEED_M_S
    if np.isfinite(sig.load).all():
        ok &= sig.load < MIN_LOAD_N
    # a reversal's neighbourhood: the filter mixes both signs of the friction there
    flips = np.flatnonzero(np.diff(np.sign(sig.v)) != 0)
    for k in flips:
        ok[max(k - sig.half, 0) : k + sig.half + 1] = False
    return ok


def _linear(cols: np.ndarray, rhs: np.ndarray, free: np.ndarray, fixed: np.ndarray):
    """``solve(rows)`` for the free columns, the fixed ones at their values."""

    def solve(rows):
        b = rhs[rows] - cols[rows][:, ~free] @ fixed[~free]
        sol, *_ = np.linalg.lstsq(cols[rows][:, free], b, rcond=None)
        theta = fixed.copy()
        theta[free] = sol
        return theta

    return solve


def _judged(params, prior, theta, low, high, free) -> list[Estimate]:
    out = []
    for i, par in enumerate(params):
        if not free[i]:
            why = "not identifiable from this experiment: the card's value"
            out.append(Estimate(par, prior[i], prior[i], prior[i], prior[i], False, why))
            continue
        out.append(Estimate(par, prior[i], theta[i], low[i], high[i], True))
    return out


def _wide(theta, low, high) -> np.ndarray:
    half = np.maximum(theta - low, high - theta)
    return ~np.isfinite(half) | (half > IDENTIFIABLE_REL * np.abs(theta)) | (theta <= 0)


def fit_linear(params, prior, cols, rhs, blocks) -> tuple[list[Estimate], float]:
    """A linear group: fitted, judged, fitted again with the unidentifiable ones fixed."""
    free = np.ones(len(params), dtype=bool)
    for _ in range(len(params)):
        theta, low, high = jackknife(_linear(cols, rhs, free, prior), blocks)
        wide = _wide(theta, low, high) & free
        if not wide.any():
            break
        free &= ~wide
    rows = np.concatenate(blocks)
    rms = float(np.sqrt(np.mean((cols[rows] @ theta - rhs[rows]) ** 2)))
    return _judged(params, prior, theta, low, high, free), rms


def fit_carriage(ex: Experiment, sig: Signals, card: BenchParams):
    """Mass, viscous and Coulomb friction on the moves (where the Stribeck term has died
    out, static friction is free of them), then static friction alone on the slow moves
    with the others fixed: a carriage that stick-slips there does not bias the rest."""
    params = [p for p in PARAMETERS if p.group == "carriage"]
    prior = np.array([getattr(card, p.field) for p in params])
    cols, fp = carriage_columns(sig, card)
    ok = sliding(sig, ex)
    found, rms = fit_linear(params, prior, cols, fp, move_blocks(ex, sig, ok))
    slow = move_blocks(ex, sig, ok, "slow")
    if len(slow) < 3:
        return found, rms
    theta = np.array([e.estimate for e in found])
    rest = fp - cols[:, :3] @ theta[:3]
    static, _ = fit_linear(params[3:], prior[3:], cols[:, 3:], rest, slow)
    return found[:3] + static, rms


# --- the valve and chambers ----------------------------------------------------------
def _chamber_residuals(sig: Signals, card: BenchParams, fields: list[str]):
    """``residuals(log theta / prior, rows)``: the pressure rates' misfit (Pa/s)."""
    prior = np.array([getattr(card, f) for f in fields])
    dpp, dpn = np.empty(sig.n), np.empty(sig.n)

    def residuals(x, rows):
        p = card.with_(**dict(zip(fields, prior * np.exp(x), strict=True))).to_array()
        chamber_rates_along(sig.xv, sig.pp, sig.pn, sig.y, sig.v, p, dpp, dpn)
        return np.concatenate([(sig.low(dpp) - sig.dpp)[rows], (sig.low(dpn) - sig.dpn)[rows]])

    return residuals, prior


def _fit_chambers(sig: Signals, card: BenchParams, fields: list[str], blocks):
    """The free ``fields`` of the chamber equations, jackknifed: ``(theta, low, high,
    rms, converged, message)``."""
    residuals, prior = _chamber_residuals(sig, card, fields)
    failed: list[str] = []

    def solve(rows):
        r = optimize.least_squares(residuals, np.zeros(len(fields)), args=(rows,),
                                   method="trf", xtol=1e-10, ftol=1e-10)  # fmt: skip
        if not r.success:
            failed.append(r.message)
        return r.x

    x, lo, hi = jackknife(solve, blocks)
    rms = float(np.sqrt(np.mean(residuals(x, np.concatenate(blocks)) ** 2)))
    return (
        prior * np.exp(x),
        prior * np.exp(lo),
        prior * np.exp(hi),
        rms,
        not failed,
        (failed[0] if failed else ""),
    )


def fit_valve(ex: Experiment, sig: Signals, card: BenchParams):
    """The valve and chambers: fitted, judged, fitted again without the unidentifiable."""
    params = [p for p in PARAMETERS if p.group == "valve"]
    full = np.array([getattr(card, p.field) for p in params])
    free = np.ones(len(params), dtype=bool)
    blocks = move_blocks(ex, sig, np.ones(sig.n, dtype=bool))
    theta, low, high = full.copy(), full.copy(), full.copy()
    rms, converged, message = float("nan"), True, ""
    while free.any():
        fields = [p.field for p, f in zip(params, free, strict=True) if f]
        t, lo, hi, rms, converged, message = _fit_chambers(sig, card, fields, blocks)
        theta[free], low[free], high[free] = t, lo, hi
        wide = _wide(t, lo, hi)
        if not wide.any():
            break
        idx = np.flatnonzero(free)
        free[idx[wide]] = False
        theta[~free], low[~free], high[~free] = full[~free], full[~free], full[~free]
    return _judged(params, full, theta, low, high, free), rms, converged, message


# --- the structure ---------------------------------------------------------------------
def fit_structure(ex: Experiment, sig: Signals, card: BenchParams, resolution_m: float):
    """The press's loaded samples: ``F = k_s y - k_s y_s + c_s v``. A rigid wall that the
    encoder cannot see yield (less than 10 counts under the press), or whose slope the
    press leaves undetermined (its interval wide, or not positive), gives its position
    alone, from where the load rose, its stiffness and damping kept from the card."""
    params = [p for p in PARAMETERS if p.group == "structure"]
    prior = np.array([getattr(card, p.field) for p in params])
    press = ex.of("press")[0]
    rows = np.arange(press.start, press.stop)
    if not np.isfinite(sig.load).all():
        return _judged(params, prior, prior, prior, prior, np.zeros(3, bool)), float("nan")
    rows = rows[(sig.load[rows] > MIN_LOAD_N) & (sig.mode[rows] > 0.5)]
    rows = _runs_edges_off(rows, sig.half)
    if rows.size < 20:
        return _judged(params, prior, prior, prior, prior, np.zeros(3, bool)), float("nan")
    blocks = np.array_split(rows, 10)
    if np.ptp(sig.y[rows]) < 10 * max(resolution_m, 1e-7):  # no yield the encoder sees
        return _rigid(params, prior, sig, blocks, card), float("nan")
    cols = np.column_stack([sig.y, np.ones(sig.n), sig.v])

    def solve(r):
        (k, c0, c), *_ = np.linalg.lstsq(cols[r], sig.load[r], rcond=None)
        return np.array([-c0 / k, k, c])

    theta, low, high = jackknife(solve, blocks)
    if _wide(theta[1:2], low[1:2], high[1:2])[0]:  # it yields, but to no slope the press finds
        return _rigid(params, prior, sig, blocks, card), float("nan")
    free = np.ones(3, dtype=bool)
    free[2] = not _wide(theta[2:], low[2:], high[2:])[0]  # damping: seldom seen
    pred = cols[rows] @ np.array([theta[1], -theta[1] * theta[0], theta[2] if free[2] else 0])
    rms = float(np.sqrt(np.mean((pred - sig.load[rows]) ** 2)))
    return _judged(params, prior, theta, low, high, free), rms


def _rigid(params, prior, sig: Signals, blocks, card: BenchParams) -> list[Estimate]:
    """A wall's position alone, from where the load rose, its stiffness and damping kept
    from the card."""

    def where(r):
        return np.array([np.mean(sig.y[r] - sig.load[r] / card.structure_stiffness_n_m)])

    theta, low, high = jackknife(where, blocks)
    free = np.array([True, False, False])
    est = np.array([theta[0], prior[1], prior[2]])
    lo = np.array([low[0], prior[1], prior[2]])
    hi = np.array([high[0], prior[1], prior[2]])
    return _judged(params, prior, est, lo, hi, free)


def fit_all(ex: Experiment, sig: Signals, card: BenchParams, resolution_m: float) -> Fit:
    carriage, rms_f = fit_carriage(ex, sig, card)
    valve, rms_p, converged, message = fit_valve(ex, sig, card)
    structure, rms_s = fit_structure(ex, sig, card, resolution_m)
    return Fit(
        carriage + valve + structure,
        converged,
        message,
        {"force_n": rms_f, "pressure_rate_pa_s": rms_p, "load_n": rms_s},
    )
