"""Reference generation: the jerk-limited move, the force profile, the cycle schedule."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fatigue_bench.campaign import assembly
from fatigue_bench.campaign.inputs import apply_checked
from fatigue_bench.campaign.inputs import load_checked as load_profile
from fatigue_bench.plant.linear import force_of
from fatigue_bench.plant.params import BenchParams
from fatigue_bench.references.cycle import build_cycle, force_profile
from fatigue_bench.references.motion import DoubleS, min_distance_for_velocity


def paper_move():
    return DoubleS(-0.227, 0.227, 0.48, 5.8, 5.8**2 / 0.48)


def test_paper_move_figures():
    m = paper_move()
    assert m.duration_s == pytest.approx(1.11, abs=0.01)
    assert m.cruise_s / m.duration_s == pytest.approx(0.70, abs=0.01)
    t = np.linspace(0, m.duration_s, 20001)
    y, v, a, j = m.sample(t)
    assert v.max() == pytest.approx(0.48, rel=1e-9)
    assert np.abs(a).max() == pytest.approx(5.8, rel=1e-3)
    assert np.abs(j).max() == pytest.approx(5.8**2 / 0.48)
    assert y[0] == -0.227 and y[-1] == pytest.approx(0.227, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(
    dist=st.floats(0.01, 1.0),
    v=st.floats(0.05, 1.0),
    a=st.floats(0.5, 20.0),
    jr=st.floats(0.3, 5.0),
    sign=st.sampled_from([-1.0, 1.0]),
)
def test_move_is_continuous_up_to_jerk_and_within_limits(dist, v, a, jr, sign):
    j = jr * a * a / v
    if dist < min_distance_for_velocity(v, a, j):
        with pytest.raises(ValueError, match="cannot reach"):
            DoubleS(0.0, sign * dist, v, a, j)
        return
    m = DoubleS(0.0, sign * dist, v, a, j)
    dt = m.duration_s / 20000
    t = np.arange(-50, 20051) * dt
    y, vel, acc, jerk = m.sample(t)
    # y, v, a continuous: each step's change is bounded by the next derivative's limit
    assert np.abs(np.diff(y)).max() <= v * dt * (1 + 1e-6)
    assert np.abs(np.diff(vel)).max() <= a * dt * (1 + 1e-6)
    assert np.abs(np.diff(acc)).max() <= j * dt * (1 + 1e-6)
    assert np.abs(vel).max() <= v * (1 + 1e-9) and np.abs(acc).max() <= a * (1 + 1e-9)
    # the derivatives are consistent: integrating v gives y, a gives v
    assert np.allclose(np.cumsum(vel[:-1]) * dt, y[1:] - y[0], atol=v * dt * 2)
    assert y[-1] == pytest.approx(sign * dist, abs=1e-12)
    assert vel[0] == vel[-1] == 0.0


def test_force_profile_shape():
    t = np.array([0.0, 0.2, 0.4, 0.65, 0.9, 1.15, 1.4, 1.65, 1.9, 2.5])
    f = force_profile(t, 5.0, 250.0, 0.4, 0.5, 0.5, 0.5)
    np.testing.assert_allclose(f, [5, 5, 5, 130, 255, 255, 255, 130, 5, 5])


def test_cycle_schedule_and_switching_logic():
    prof = load_profile("brun2000")
    ref = assembly.cycle_reference(prof)
    thr = prof.references.switch.threshold_m
    k1, k2 = ref.k_switch_force, ref.k_switch_position
    assert ref.duration_s == pytest.approx(5.39, abs=0.01)
    # position -> force exactly where y_d first reaches the threshold on the forward move
    assert ref.y_d[k1] >= thr > ref.y_d[k1 - 1]
    assert not ref.want_force[:k1].any() and ref.want_force[k1:k2].all()
    # force -> position once the force is back at the baseline and y_d is at or below thr
    assert k2 > ref.k_force_end
    assert ref.y_d[k2] <= thr < ref.y_d[k2 - 1]
    assert np.all(ref.f_d[ref.k_force_end :] == ref.base_n)
    assert not ref.want_force[k2:].any()
    # the force phase begins with the wait at the baseline, then the ramp
    wait = int(round(prof.references.force.wait_s / ref.dt))
    assert np.all(ref.f_d[k1 : k1 + wait + 1] == ref.base_n)
    assert ref.f_d.max() == pytest.approx(ref.base_n + 250.0)


def test_force_end_release_hands_back_at_the_force_references_end():
    prof = load_profile("brun2000")
    paper = assembly.cycle_reference(prof)
    prof = apply_checked(prof, {"references.switch.release": "force-end"}, "test")
    ref = assembly.cycle_reference(prof)
    k1, k2 = ref.k_switch_force, ref.k_switch_position
    # the same switch into force control, the same references
    assert k1 == paper.k_switch_force and np.array_equal(ref.y_d, paper.y_d)
    assert np.array_equal(ref.f_d, paper.f_d)
    # back to position control at the sample after the force reference's last one, where
    # the backward move has only begun: y_d still beyond the threshold, its speed ~0
    assert k2 == ref.k_force_end + 1 < paper.k_switch_position
    assert ref.want_force[k1:k2].all() and not ref.want_force[k2:].any()
    assert ref.y_d[k2] > prof.references.switch.threshold_m
    assert abs(ref.v_d[k2]) < 1e-4 and ref.k_backward[0] == ref.k_force_end


def test_force_reference_trajectory_satisfies_the_model():
    prof = load_profile("brun2000")
    bp = BenchParams.from_bench(prof.bench)
    from fatigue_bench.control.force_reference import force_state_reference

    ref = build_cycle(assembly.cycle_config(prof), bp)
    fsr = force_state_reference(bp, ref)
    sl = slice(ref.k_switch_force, ref.k_force_end + 1)
    est = force_of(bp, fsr.p_pd[sl], fsr.p_nd[sl])
    np.testing.assert_allclose(est, ref.f_d[sl], atol=1e-6)  # Eq. 7 holds at every instant
    assert np.all(np.abs(fsr.u_d[sl]) < bp.u_max_v)
    pr = np.concatenate([fsr.p_pd[sl], fsr.p_nd[sl]])
    assert pr.min() > bp.atmospheric_pressure_pa and pr.max() < bp.supply_pressure_pa
