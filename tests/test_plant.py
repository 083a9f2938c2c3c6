"""The simulated bench: physics invariants, linear model, the integrator against solve_ivp."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fatigue_bench.campaign.inputs import load_checked as load_profile
from fatigue_bench.plant.flow import chamber_flow
from fatigue_bench.plant.integrator import advance
from fatigue_bench.plant.linear import (
    chamber_volumes,
    force_of,
    force_point,
    position_model,
    zero_flow_pressure,
)
from fatigue_bench.plant.model import applied_force, contact_force, derivatives
from fatigue_bench.plant.params import X_PN, X_PP, X_V, X_XV, X_Y, BenchParams
from fatigue_bench.plant.simulate import rest_state

from .support.reference_plant import reference_response

DT = 1e-3


@pytest.fixture(scope="module")
def bp() -> BenchParams:
    return BenchParams.from_bench(load_profile("brun2000").bench)


SUBSTEPS = load_profile("brun2000").control.substeps  # the default


def run_fixed(bp, x0, u, substeps=SUBSTEPS):
    p, x = bp.to_array(), np.array(x0, dtype=float)
    out = np.empty((len(u), x.size))
    for k in range(len(u)):
        out[k] = x
        advance(x, u[k], p, DT, substeps)
    return out


# open loop: move forward, press on the structure, release, move back to the end stop
PRESS_RELEASE = np.concatenate(
    [np.zeros(100), 3 * np.ones(1400), 0.5 * np.ones(500), -2 * np.ones(600), -4 * np.ones(1000)]
)


def test_u0_equilibrium(bp):
    p = bp.to_array()
    pe = zero_flow_pressure(bp, 0.0)
    assert pe == pytest.approx(4.2e5, rel=0.01)  # docs/bench.md: "near 4.2 bar"
    assert abs(chamber_flow(0.0, pe, p)[0]) < 1e-15
    x = rest_state(bp, 0.0)
    dx = np.zeros(6)
    derivatives(x, 0.0, p, dx)
    assert dx[X_PP] == pytest.approx(0.0, abs=1e-6)
    assert dx[X_PN] == pytest.approx(0.0, abs=1e-6)


def test_default_bench_linear_model_matches_card(bp):
    m = position_model(bp, 0.0)
    assert m.omega_ol_rad_s / (2 * math.pi) == pytest.approx(2.5, rel=0.03)
    assert m.b_m_s3_v == pytest.approx(28.0, rel=0.03)
    assert 0 < m.zeta_ol < 1
    assert m.omega_ol_rad_s >= m.omega_cyl_rad_s


def state_space(lin, bp) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of Eq. 2 for the state ``[dp_P, dp_N, dv, dy]``, from the position model
    ``lin`` (its fields are what the test checks against a numerical Jacobian)."""
    vp, vn = chamber_volumes(bp, lin.y_m)
    k, krt, m = bp.polytropic_index, bp.krt, bp.mass_kg
    a = np.array(
        [
            [-1 / lin.tau_p_s, 0.0, -k * lin.p_p_eq_pa * bp.area_p_m2 / vp, 0.0],
            [0.0, -1 / lin.tau_n_s, k * lin.p_n_eq_pa * bp.area_n_m2 / vn, 0.0],
            [bp.area_p_m2 / m, -bp.area_n_m2 / m, -bp.viscous_n_s_m / m, 0.0],
            [0.0, 0.0, 1.0, 0.0],
        ]
    )
    b = np.array([krt / vp * lin.g_u_p, -krt / vn * lin.g_u_n, 0.0, 0.0])
    return a, b


def test_linear_model_matches_numerical_jacobian(bp):
    # Eq. 2 neglects dry friction and the valve dynamics
    lin = bp.with_(coulomb_n=0.0, static_n=0.0, valve_dynamics=0.0)
    p = lin.to_array()
    for y in (-0.15, 0.0, 0.1):
        m = position_model(lin, y)
        a, b = state_space(m, lin)
        x0 = rest_state(lin, y)
        x0[X_Y] = y
        f0 = np.zeros(6)
        num = np.zeros((4, 4))
        steps = [1.0, 1.0, 1e-6, 1e-7]  # Pa, Pa, m/s, m
        for j, h in enumerate(steps):
            xp, xm = x0.copy(), x0.copy()
            xp[j] += h
            xm[j] -= h
            fp, fm = np.zeros(6), np.zeros(6)
            derivatives(xp, 0.0, p, fp)
            derivatives(xm, 0.0, p, fm)
            num[:, j] = (fp[:4] - fm[:4]) / (2 * h)
        np.testing.assert_allclose(num, a, rtol=1e-4, atol=1e-9)
        # the spool has a kink at u = 0: Eq. 2's B is the mean of the one-sided slopes
        fu, fd = np.zeros(6), np.zeros(6)
        derivatives(x0, 1e-6, p, fu)
        derivatives(x0, -1e-6, p, fd)
        derivatives(x0, 0.0, p, f0)
        mean_slope = 0.5 * ((fu - f0) + (f0 - fd))[:4] / 1e-6
        np.testing.assert_allclose(mean_slope, b, rtol=1e-4)


@pytest.mark.parametrize("friction", [False, True], ids=["viscous-only", "dry-friction"])
def test_fixed_step_against_solve_ivp(bp, friction):
    bench = bp if friction else bp.with_(coulomb_n=0.0, static_n=0.0)
    x0 = rest_state(bench, -0.227)
    ref = reference_response(x0, PRESS_RELEASE, bench.to_array(), DT, rtol=1e-9)
    fx = run_fixed(bench, x0, PRESS_RELEASE)
    # the sequence presses on the structure and releases it
    assert ref[:, X_Y].max() > bench.structure_position_m
    assert ref[-1, X_Y] < 0
    dy = np.abs(fx[:, X_Y] - ref[:, X_Y]).max()
    dp = np.abs(fx[:, :2] - ref[:, :2]).max()
    # At the default step (one RK4 step a period in free motion, the contacts and stick
    # and slip stepping on their own): measured 0.03 um and 0.3 Pa without dry friction,
    # 0.16 um and 2.0 Pa with it (before the spool's motion within a step was integrated
    # in closed form: 0.56 um and 4.9 Pa; the integrator before that: 5.3 um and 61 Pa)
    assert dy < 0.4e-6, f"position deviation {dy * 1e3:.4f} mm"
    assert dp < 4.0, f"pressure deviation {dp:.1f} Pa"


def test_a_command_new_every_period_against_solve_ivp(bp):
    """The closed loop's command changes every period, so the spool rings within every
    period and crosses its null and turns back within one: one RK4 step a period, with
    what its stages miss of the spool added in closed form and the step ended at a turn
    across the null, follows Radau at rtol 1e-10 to a third of a nanometre and 4 mPa
    (measured; without the two, 61 nm and 0.87 Pa)."""
    k = np.arange(400)
    u = 1.5 * np.sin(2 * np.pi * k / 60) + 0.4 * np.random.default_rng(7).standard_normal(k.size)
    x0 = rest_state(bp, 0.0)
    ref = reference_response(x0, u, bp.to_array(), DT, rtol=1e-10)
    fx = run_fixed(bp, x0, u)
    assert np.ptp(ref[:, X_Y]) > 0.01  # the carriage moves to and fro, sticking at times
    assert np.abs(fx[:, X_Y] - ref[:, X_Y]).max() < 3e-9
    assert np.abs(fx[:, :2] - ref[:, :2]).max() < 0.04


def test_the_spools_closed_forms_against_its_numerical_motion(bp):
    """``spool_integrals`` and ``spool_turn`` against the spool integrated numerically."""
    from scipy.integrate import cumulative_trapezoid

    from fatigue_bench.plant.params import P_VZ
    from fatigue_bench.plant.spool import spool_after, spool_integrals, spool_turn
    from fatigue_bench.plant.spool import valve_transition as transition

    p = bp.to_array()
    for z in (0.7, 1.0, 1.6):  # ringing, critical, overdamped
        q = p.copy()
        q[P_VZ] = z
        for e0, de0 in ((0.8, -2500.0), (-0.3, 900.0), (0.5, 0.0)):
            t = np.linspace(0.0, 2e-3, 20001)
            e = np.array([spool_after(e0, de0, 0.0, transition(ti, q))[0] for ti in t])
            de = np.array([spool_after(e0, de0, 0.0, transition(ti, q))[1] for ti in t])
            j1 = cumulative_trapezoid(e, t, initial=0.0)
            j2 = cumulative_trapezoid(j1, t, initial=0.0)
            j3 = cumulative_trapezoid(j2, t, initial=0.0)
            got = spool_integrals(e0, de0, e[-1], de[-1], t[-1], q)
            np.testing.assert_allclose(got, (j1[-1], j2[-1], j3[-1]), rtol=1e-6, atol=1e-15)
            sign = np.sign(de[1:])  # from the first instant after the start
            turns = np.flatnonzero(sign[1:] != sign[:-1])
            if turns.size:
                assert spool_turn(e0, de0, q) == pytest.approx(t[turns[0] + 2], abs=2e-7)
            else:  # none within the window (at critical or over-damping, none at all)
                assert spool_turn(e0, de0, q) > t[-1], (z, e0, de0)


def test_carriage_stays_stuck_until_force_beats_static_friction(bp):
    closed = bp.with_(c_leak_in_m3_s_pa=0.0, c_leak_out_m3_s_pa=0.0, valve_dynamics=0.0)
    for f_net, moves in ((0.9 * bp.static_n, False), (1.1 * bp.static_n, True)):
        x = rest_state(closed, 0.0)
        x[X_PN] = 4.0e5
        x[X_PP] = (
            f_net
            + closed.area_n_m2 * x[X_PN]
            + (closed.area_p_m2 - closed.area_n_m2) * closed.atmospheric_pressure_pa
        ) / closed.area_p_m2
        out = run_fixed(closed, x, np.zeros(500))
        moved = np.abs(out[:, X_Y]).max()
        if moves:
            assert moved > 1e-4
        else:
            assert moved == 0.0
            assert np.all(out[:, X_V] == 0.0)


def test_breakaway_happens_when_applied_force_reaches_static_friction(bp):
    p = bp.to_array()
    x = rest_state(bp, -0.1)
    x[X_PN] = 4.0e5  # start with no net force on the piston
    x[X_PP] = (
        bp.area_n_m2 * x[X_PN] + (bp.area_p_m2 - bp.area_n_m2) * bp.atmospheric_pressure_pa
    ) / bp.area_p_m2
    u = np.full(3000, 0.05)  # a slow pressure build-up
    for k in range(len(u)):
        if x[X_V] != 0.0:
            break
        f_before = applied_force(x, p)
        advance(x, u[k], p, DT, 3)
    assert x[X_V] != 0.0
    assert abs(f_before) == pytest.approx(bp.static_n, abs=2.0)


def test_contact_only_pushes(bp):
    p = bp.to_array()
    ys = bp.structure_position_m
    assert contact_force(ys - 1e-3, 0.0, p) == 0.0
    assert contact_force(ys + 1e-5, 0.0, p) == pytest.approx(bp.structure_stiffness_n_m * 1e-5)
    assert contact_force(ys + 1e-6, -1.0, p) == 0.0  # separating fast: no pull
    fx = run_fixed(bp, rest_state(bp, -0.227), PRESS_RELEASE)
    forces = np.array([contact_force(s[X_Y], s[X_V], p) for s in fx])
    assert forces.min() >= 0.0 and forces.max() > 100.0


def test_pressures_stay_between_atmosphere_and_supply(bp):
    seq = np.concatenate(
        [
            10 * np.ones(800),
            -10 * np.ones(800),
            10 * np.ones(1200),
            np.zeros(500),
            -10 * np.ones(1500),
        ]
    )
    fx = run_fixed(bp, rest_state(bp, 0.0), seq)
    pr = fx[:, :2]
    patm, ps = bp.atmospheric_pressure_pa, bp.supply_pressure_pa
    # at rest the valve flows hold every pressure between atmosphere and supply
    rest = np.abs(fx[:, X_V]) < 1e-3
    assert rest.sum() > 500
    assert pr[rest].min() >= patm * (1 - 1e-9) and pr[rest].max() <= ps * (1 + 1e-9)
    # in motion a chamber is compressed above supply or expanded below atmosphere for a
    # moment (full-speed bounces on the end stops at 0.5 m/s); physical, and bounded
    assert pr.min() >= 0.9 * patm and pr.max() <= 1.1 * ps


def test_mass_conservation_with_valve_closed(bp):
    closed = bp.with_(
        c_leak_in_m3_s_pa=0.0,
        c_leak_out_m3_s_pa=0.0,
        coulomb_n=0.0,
        static_n=0.0,
        valve_dynamics=0.0,
    )
    x = rest_state(closed, 0.0)
    x[X_V] = 0.2  # the carriage bounces on the two air springs
    fx = run_fixed(closed, x, np.zeros(2000), substeps=5)
    k = closed.polytropic_index
    vp = closed.dead_volume_p_m3 + closed.area_p_m2 * (closed.stroke_m / 2 + fx[:, X_Y])
    vn = closed.dead_volume_n_m3 + closed.area_n_m2 * (closed.stroke_m / 2 - fx[:, X_Y])
    assert np.ptp(fx[:, X_Y]) > 5e-3
    # polytropic closed chamber: p V^k constant, i.e. its mass p^(1/k) V is conserved
    for pr, vol in ((fx[:, X_PP], vp), (fx[:, X_PN], vn)):
        mass = pr ** (1 / k) * vol
        assert np.ptp(mass) / mass[0] < 1e-8


def test_force_point_holds_the_force_at_rest(bp):
    for f in (0.0, 125.0, 250.0):
        pt = force_point(bp, f)
        assert force_of(bp, pt.p_p_pa, pt.p_n_pa) == pytest.approx(f, abs=1e-6)
        p = bp.to_array()
        assert abs(chamber_flow(pt.u_v, pt.p_p_pa, p)[0]) < 1e-12
        assert abs(chamber_flow(-pt.u_v, pt.p_n_pa, p)[0]) < 1e-12


@pytest.mark.parametrize("speed, force", [(0.5e-3, 40.0), (0.95e-3, 60.0), (2.0e-3, 100.0)])
def test_a_landing_holds_the_force_of_an_independent_integration(bp, speed, force):
    """Open loop: the carriage creeps into the rigid structure under a held command and
    comes to rest on it. The force it holds there hangs on where the ringing contact
    sticks; the default step must hold the same force as Radau with located stick events
    (within 1 N; measured within 0.03 N, against 6 N off for the integrator before)."""
    p = bp.to_array()
    pt = force_point(bp, force)
    x0 = np.zeros(6)
    x0[X_PP], x0[X_PN], x0[X_XV] = pt.p_p_pa, pt.p_n_pa, pt.u_v
    x0[X_Y], x0[X_V] = bp.structure_position_m - 20e-6, speed
    u = np.full(300, pt.u_v)
    ref = reference_response(x0, u, p, DT, rtol=1e-10)
    ours = run_fixed(bp, x0, u)
    held_ref = contact_force(ref[-1, X_Y], ref[-1, X_V], p)
    held = contact_force(ours[-1, X_Y], ours[-1, X_V], p)
    assert ours[-1, X_V] == 0.0 and ours[-1, X_Y] > bp.structure_position_m  # stuck on it
    # at rest for the last quarter second
    assert np.ptp([contact_force(z[X_Y], z[X_V], p) for z in ours[-250:]]) < 1e-9
    assert held == pytest.approx(held_ref, abs=1.0)
    assert held > 0.5 * force


def test_the_valve_lag_is_exact(bp):
    """The spool's transition over a step is the matrix exponential of its linear lag."""
    from scipy.linalg import expm

    from fatigue_bench.plant.spool import valve_transition

    w = bp.valve_omega_rad_s
    for damping in (bp.valve_damping, 1.0, 1.6):  # under-, critically and over-damped
        ad = np.array([[0.0, 1.0], [-w * w, -2 * damping * w]])
        q = bp.with_(valve_damping=damping).to_array()
        for tau in (1e-5, 5e-4, 1e-3):
            got = np.array(valve_transition(tau, q)).reshape(2, 2)
            np.testing.assert_allclose(got, expm(ad * tau), rtol=1e-9, atol=1e-12 * w * w)


def test_a_period_the_integrator_cannot_finish_is_an_error(bp, monkeypatch):
    """A period that needs more steps than the bound stops the run with an error; it is
    never cut short in silence (the interpreted step, with the bound lowered)."""
    import fatigue_bench.plant.integrator as integrator

    p = bp.to_array()
    pt = force_point(bp, 60.0)
    x = np.zeros(6)
    x[X_PP], x[X_PN], x[X_XV] = pt.p_p_pa, pt.p_n_pa, pt.u_v
    x[X_Y], x[X_V] = bp.structure_position_m + 1e-6, 1e-3  # ringing in the contact
    step = integrator.advance.py_func
    before = x.copy()
    step(x, pt.u_v, p, DT, 1)  # the bound as shipped: the period completes
    assert not np.array_equal(x, before)
    monkeypatch.setattr(integrator, "MAX_STEPS", 3)
    with pytest.raises(RuntimeError, match="did not finish a control period"):
        step(before.copy(), pt.u_v, p, DT, 1)
