"""Controllers: designed poles, the compiled laws against their equations, the closed loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fatigue_bench.campaign import assembly
from fatigue_bench.campaign.inputs import load_checked as load_profile
from fatigue_bench.control.design import design_controller
from fatigue_bench.control.layout import MODE_FORCE, MODE_POSITION, REF, R, S
from fatigue_bench.control.pack import controller_constants
from fatigue_bench.control.step import new_state, position_law
from fatigue_bench.control.strategies import supervise
from fatigue_bench.plant.linear import force_point
from fatigue_bench.plant.params import BenchParams


@pytest.fixture(scope="module")
def setup():
    prof = load_profile("brun2000")
    bp = BenchParams.from_bench(prof.bench)
    d = design_controller(assembly.control_config(prof), bp)
    return prof, bp, d, controller_constants(assembly.control_config(prof), bp, d)


def test_position_error_dynamics_on_the_linear_model(setup):
    """Third-order model (Eq. 3) + compiled law: the tracking error has the designed poles."""
    prof, bp, d, c = setup
    m = d.position.model
    w2, zw2, b = m.omega_ol_rad_s**2, 2 * m.zeta_ol * m.omega_ol_rad_s, m.b_m_s3_v
    ref = np.zeros(REF.size)
    ref[R.y_d], ref[R.v_d], ref[R.a_d], ref[R.j_d] = 0.01, 0.2, 1.0, 5.0

    def closed_loop(z):  # z = [y, v, a] with exact state feedback
        st = new_state()
        st[S.y_hat], st[S.v_hat] = z[0], z[1]
        u = position_law(st, z[2], ref, c, 0.0, 0.0)[0]
        return np.array([z[1], z[2], -w2 * z[1] - zw2 * z[2] + b * u])

    z0 = np.array([ref[R.y_d], ref[R.v_d], ref[R.a_d]])
    jac = np.column_stack(
        [(closed_loop(z0 + h) - closed_loop(z0 - h)) / (2e-6) for h in np.eye(3) * 1e-6]
    )
    # a triple root is ill-conditioned: compare the characteristic polynomials
    char = np.real(np.poly(jac))
    np.testing.assert_allclose(
        char, [1.0, d.position.k_a, d.position.k_v, d.position.k_y], rtol=1e-5
    )
    w = 2 * math.pi * prof.control.position.bandwidth_hz
    np.testing.assert_allclose(np.abs(np.roots(char)), w, rtol=2e-3)  # triple pole at -w
    # on the reference with zero error the law commands exactly the feedforward jerk
    assert closed_loop(z0)[2] == pytest.approx(ref[R.j_d], rel=1e-9)


def test_transfer_transient_makes_the_switch_seamless(setup):
    _, _, d, c = setup
    ref = np.zeros(REF.size)
    ref[R.y_d], ref[R.v_d] = 0.2265, -0.04
    st = new_state()
    st[S.y_hat], st[S.v_hat] = 0.2272, 0.0
    a_hat = 0.0
    u_plain = position_law(st, a_hat, ref, c, 0.0, 0.0)[0]
    st[S.e_y], st[S.e_v], st[S.e_a] = st[S.y_hat] - ref[R.y_d], st[S.v_hat] - ref[R.v_d], a_hat
    u_reinit = position_law(st, a_hat, ref, c, 0.0, 0.0)[0]
    assert abs(u_reinit) < 0.2 * abs(u_plain)  # the re-initialised law does not jump
    # and its transient decays: A_d of the transfer is stable
    assert np.abs(np.linalg.eigvals(d.transfer.a_d)).max() < 1.0


def test_force_loop_pole_on_eq11(setup):
    prof, bp, d, _ = setup
    lam = 2 * math.pi * prof.control.force.bandwidth_hz
    for f, kp, kn in zip(d.force.force_n, d.force.k_p, d.force.k_n, strict=True):
        pt = force_point(bp, float(f))
        a = np.diag([-1 / pt.tau_p_s, -1 / pt.tau_n_s])
        b = np.array([pt.b_p_pa_s_v, -pt.b_n_pa_s_v])
        acl = a - np.outer(b, [kp, kn])
        eig = np.sort(np.linalg.eigvals(acl).real)
        assert np.all(eig < 0)  # stable at every operating point
        assert eig[0] == pytest.approx(-lam, rel=0.05)  # the force-error pole where designed


def test_observer_poles(setup):
    prof, _, d, _ = setup
    o = d.observer
    c_row = np.array([1.0, 0.0, 0.0, 0.0])
    eig = np.linalg.eigvals(o.a_d - np.outer(o.l, c_row @ o.a_d))
    z = math.exp(-2 * math.pi * prof.control.observer.bandwidth_hz * prof.control.sample_period_s)
    np.testing.assert_allclose(np.abs(eig), z, rtol=1e-3)


def _contact_constants(prof_name="brun2000"):
    prof = load_profile(prof_name)
    sw = prof.references.switch.model_copy(update={"strategy": "contact"})
    prof = prof.model_copy(update={"references": prof.references.model_copy(update={"switch": sw})})
    bp = BenchParams.from_bench(prof.bench)
    return prof, controller_constants(
        assembly.control_config(prof), bp, design_controller(assembly.control_config(prof), bp)
    )


def test_contact_strategy_switches_on_sensed_contact_only():
    prof, c = _contact_constants()
    st = new_state()
    ref = np.zeros(REF.size)
    meas = np.array([0.2265, 4e5, 4e5, 0.0])  # y, p_P, p_N, load cell
    assert supervise(st, meas, ref, c)[0] == MODE_POSITION  # before the threshold
    ref[R.want_force] = 1.0
    for _ in range(50):  # approaching: no contact felt yet
        assert supervise(st, meas, ref, c)[0] == MODE_POSITION
    assert st[S.approach_k] == 49
    meas[3] = prof.references.switch.contact_detect_n + 1.0
    assert supervise(st, meas, ref, c)[0] == MODE_FORCE  # contact sensed
    meas[3] = 0.0
    assert supervise(st, meas, ref, c)[0] == MODE_FORCE  # and it stays in force control
    ref[R.want_force] = 0.0
    assert supervise(st, meas, ref, c)[0] == MODE_POSITION  # back as the paper
    assert st[S.approach_k] == -1


def _landing_constants():
    prof = load_profile("load-control")
    bp = BenchParams.from_bench(prof.bench)
    cfg = assembly.control_config(prof)
    return prof, bp, controller_constants(cfg, bp, design_controller(cfg, bp))


def test_a_soft_landing_does_not_pull_back_a_carriage_at_rest_pushed_below_sliding_friction():
    """The move over, a carriage that came to rest beyond its end is not pulled back by the
    creep when its push is below the card's sliding friction (it cannot go on with it): the
    creep's reference starts a lead behind it and moves on at the creep's speed. Pushed
    above the sliding friction, or still moving, it is pulled back as before (the reference
    grows from the move's end at the creep's speed)."""
    from fatigue_bench.control.layout import C

    prof, bp, c = _landing_constants()
    end, past, lead = 0.227, 1.5e-4, c[C.app_lead]
    ref = np.zeros(REF.size)
    ref[R.want_force], ref[R.y_d] = 1.0, end  # the move is over: v_d = a_d = 0
    meas = np.array([end + past, 4e5, 4e5, 0.0])

    def offsets(push, v_hat, samples=40):
        st = new_state()
        st[S.y_hat], st[S.v_hat], st[S.f_prev] = end + past, v_hat, push
        out = [supervise(st, meas, ref, c) for _ in range(samples)]
        return np.array([o[1] for o in out]), np.array([o[2] for o in out])

    creep = c[C.v_app] * c[C.dt] * np.arange(1, 41)
    dy, dv = offsets(push=0.5 * bp.coulomb_n, v_hat=0.0)
    np.testing.assert_allclose(dy, past - lead + creep - creep[0], rtol=1e-9)
    np.testing.assert_allclose(dv, c[C.v_app], rtol=1e-9)
    for push, v_hat in ((1.2 * bp.coulomb_n, 0.0), (0.5 * bp.coulomb_n, 1e-2)):
        dy, dv = offsets(push, v_hat)
        np.testing.assert_allclose(dy, creep, rtol=1e-9)  # pulled back, as ever


def test_contact_strategy_switches_anyway_when_the_ramp_is_due():
    prof, c = _contact_constants()
    st, ref = new_state(), np.zeros(REF.size)
    ref[R.want_force] = 1.0
    meas = np.array([0.2265, 4e5, 4e5, 0.0])
    wait = round(prof.references.force.wait_s / prof.control.sample_period_s)
    modes = [supervise(st, meas, ref, c)[0] for _ in range(wait + 1)]
    assert modes[-1] == MODE_FORCE and modes[-2] != MODE_FORCE


def test_in_position_window_stops_the_push_only_while_the_reference_rests(setup):
    """Within ``control.position.in_position_m`` of a resting reference the position error
    pushes no more (the stuck carriage is not driven to a breakaway that slips it past);
    outside the window, or while the reference moves, the law is the paper's."""
    from fatigue_bench.control.layout import C

    prof, bp, d, c = setup
    windowed = c.copy()
    windowed[C.in_pos] = 4e-5
    st = new_state()
    st[S.y_hat] = -0.227 + 3e-5  # stuck 30 um short of a resting reference
    ref = np.zeros(REF.size)
    ref[R.y_d] = -0.227
    plain_fb = position_law(st, 0.0, ref, c, 0.0, 0.0)[1]
    assert plain_fb != 0.0 and position_law(st, 0.0, ref, windowed, 0.0, 0.0)[1] == 0.0
    st[S.y_hat] = -0.227 + 5e-5  # outside the window: pushed as ever
    assert position_law(st, 0.0, ref, windowed, 0.0, 0.0) == position_law(st, 0.0, ref, c, 0.0, 0.0)
    st[S.y_hat], ref[R.v_d] = -0.227 + 3e-5, 1e-3  # the reference moves: pushed as ever
    assert position_law(st, 0.0, ref, windowed, 0.0, 0.0) == position_law(st, 0.0, ref, c, 0.0, 0.0)
    # a creep held at its lead (dy grows no more, dv = 0) is still pushed: it is no rest
    ref[R.v_d], dy = 0.0, 2e-5
    st[S.y_hat] = -0.227 + dy - 1e-5
    assert position_law(st, 0.0, ref, windowed, dy, 0.0) == position_law(st, 0.0, ref, c, dy, 0.0)


def test_in_position_the_law_takes_the_net_push_to_zero(setup):
    """In the window the chambers' net push decays to zero in ``HOLD_S``: static friction
    then holds the carriage with its whole margin while the chambers drift at rest (the
    leaks), where a push left as it stopped slipped it past once the drift reached static
    friction. Outside the window the push plays no part in the law."""
    from fatigue_bench.control.layout import C
    from fatigue_bench.control.pack import HOLD_S

    prof, bp, d, c = setup
    windowed = c.copy()
    windowed[C.in_pos] = 4e-5
    st = new_state()
    ref = np.zeros(REF.size)
    ref[R.y_d] = -0.227
    st[S.y_hat] = -0.227 + 3e-5
    fb = {}
    for push in (-20.0, 0.0, 20.0):
        st[S.f_prev] = push
        fb[push] = position_law(st, 0.0, ref, windowed, 0.0, 0.0)[1]
    assert fb[0.0] == 0.0 and fb[-20.0] > 0.0 and fb[20.0] == -fb[-20.0]
    # the command's jerk is the push's rate over the mass: 20 N taken away in HOLD_S
    assert fb[-20.0] * c[C.b] == pytest.approx(20.0 / (HOLD_S * bp.mass_kg))
    st[S.y_hat] = -0.227 + 5e-5  # outside the window the push is not the law's business
    assert position_law(st, 0.0, ref, windowed, 0.0, 0.0) == position_law(st, 0.0, ref, c, 0.0, 0.0)


def test_the_governor_holds_the_command_and_the_reference_gives_way(setup):
    """Where the position law's command would pass ``GOVERN_SHARE`` of the valve's range,
    the command is held there and the transfer transient (the reference the law tracks)
    takes the jerk the valve cannot give, over one period; under the limit, or with the
    governor off, nothing changes."""
    from fatigue_bench.control.layout import C
    from fatigue_bench.control.pack import GOVERN_SHARE
    from fatigue_bench.control.step import govern

    prof, bp, d, c = setup
    assert c[C.u_gov] == pytest.approx(GOVERN_SHARE * bp.u_max_v)
    st = new_state()
    st[S.y_hat] = 0.01  # 10 mm behind a reference that moves on at speed
    ref = np.zeros(REF.size)
    ref[R.y_d], ref[R.v_d] = 0.0, -0.3
    u_law = position_law(st, 0.0, ref, c, 0.0, 0.0)[0]
    assert u_law < -c[C.u_max]
    before = st[[S.e_y, S.e_v, S.e_a]].copy()
    rest = 0.5  # the bumpless offset and the learnt feed-forward
    held = govern(st, c, u_law, rest)
    assert held + rest == pytest.approx(-c[C.u_gov])
    jerk = c[C.b] * (held - u_law)  # the jerk the valve cannot give, positive here
    tr_b = c[C.tr_b : C.tr_b + 3]
    np.testing.assert_allclose(st[[S.e_y, S.e_v, S.e_a]] - before, tr_b * jerk)
    # a jerk held over a period: its acceleration, velocity, position
    dt = c[C.dt]
    np.testing.assert_allclose(tr_b, [dt**3 / 6, dt**2 / 2, dt], rtol=0.05)
    st2 = new_state()
    assert govern(st2, c, 1.0, 0.5) == 1.0 and not st2[[S.e_y, S.e_v, S.e_a]].any()


def test_the_governor_keeps_a_weak_valve_off_its_stop():
    """On a bench whose valve gives a quarter less flow than the card's
    (``tests/data/governed.yaml``) the paper's law is driven to the valve's stop at the
    release's catch-up; with the governor, the command stays at 98 % and the position
    error it costs is small."""
    from pathlib import Path

    from fatigue_bench.campaign.inputs import apply_checked

    from .support.simulate import simulate

    prof = load_profile(str(Path(__file__).parent / "data" / "governed.yaml"))
    paper = apply_checked(prof, {"control.position.governor": False}, "--set")
    governed, _ = simulate(prof, 1)
    clipped, _ = simulate(paper, 1)
    assert clipped.u_sat_frac.iloc[0] > 0.0 and clipped.u_gov_frac.iloc[0] == 0.0
    assert governed.u_sat_frac.iloc[0] == 0.0 and governed.u_gov_frac.iloc[0] > 0.0
    assert governed.u_max_v.iloc[0] == pytest.approx(0.98 * prof.bench.valve.u_max_v)
    assert governed.pos_mae_mm.iloc[0] < clipped.pos_mae_mm.iloc[0] + 0.05


def test_creeping_on_to_the_structure_the_pressure_filter_takes_its_approach_gain(setup):
    """While a creep approaches the structure (``approach_k`` running, no contact yet) the
    pressure filter corrects with ``control.observer.approach_pressure_filter_hz``: at 0
    the chambers' model alone carries the estimate and the transducers are not heard. Out
    of an approach, and in every profile that does not state the key, the gain is the
    filter's own."""
    from fatigue_bench.control.layout import C
    from fatigue_bench.control.step import filter_pressures
    from fatigue_bench.plant.sensors import M_PN, M_PP

    prof, bp, d, c = setup
    assert c[C.k_pf_app] == c[C.k_pf] > 0.0  # brun2000 states no approach gain
    model_only = c.copy()
    model_only[C.k_pf_app] = 0.0
    p_nom = bp.to_array()

    def estimate(approach_k, contact_seen, p_meas):
        st = new_state()
        st[S.started], st[S.y_hat], st[S.u_prev] = 1.0, 0.2268, 0.05
        st[S.p_p_hat], st[S.p_n_hat] = 4.0e5, 3.5e5
        st[S.approach_k], st[S.contact_seen] = approach_k, contact_seen
        meas = np.zeros(4)
        meas[M_PP] = meas[M_PN] = p_meas
        filter_pressures(st, meas, model_only, p_nom)
        return st[S.p_p_hat], st[S.p_n_hat]

    creeping = [estimate(12.0, 0.0, p) for p in (2e5, 6e5)]
    assert creeping[0] == creeping[1]  # the model alone: what the sensors say is not heard
    assert estimate(-1.0, 0.0, 2e5) != estimate(-1.0, 0.0, 6e5)  # no approach: corrected
    assert estimate(12.0, 1.0, 2e5) != estimate(12.0, 1.0, 6e5)  # contact sensed: corrected
    designed = design_controller(
        assembly.control_config(load_profile("load-control")), bp
    ).observer
    assert designed.approach_pressure_gain < designed.pressure_gain / 10  # load-control: slower
