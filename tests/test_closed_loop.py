"""The hybrid controller on the default simulated bench, first 20 cycles of the paper's benchmark.

Valve dynamics, dry friction and sensor noise on; the controller designed from
the nominal linear models only. The bounds are the paper's measured results
(docs/bench.md section 5) where the simulation reaches them; where it does not, the
bound states what is reached and the test says so.
"""

from __future__ import annotations

import pandas as pd
import pytest

from fatigue_bench.campaign import assembly
from fatigue_bench.campaign.inputs import apply_checked
from fatigue_bench.campaign.inputs import load_checked as load_profile
from fatigue_bench.sim.simulated import SimulatedBench

from .support.simulate import simulate


@pytest.fixture(scope="module")
def first20() -> pd.DataFrame:
    return simulate(load_profile("brun2000"), 20)[0]


def test_position_tracking_meets_the_paper(first20):
    assert (first20.pos_mae_mm <= 1.6).all()
    assert first20.static_err_fwd_mm.abs().max() <= 0.6
    assert first20.static_err_bwd_mm.abs().max() <= 0.6
    # the stiction at the start of the backward move (paper: 38 mm) stays far smaller here
    assert (first20.pos_max_err_mm < 38).all()


def test_force_tracking(first20):
    assert (first20.force_mae_n <= 3.5).all()
    # Paper: about 14 N. The largest error is at the switching instant: the force that
    # following the reference still takes there (-3.6 N at 226.8 mm, -13 N at 226.5 mm)
    # plus the pressure sensors' noise.
    assert (first20.force_max_err_n <= 14.0).all()


def test_command_never_saturates_and_switches_are_smooth(first20):
    assert (first20.u_sat_frac == 0.0).all()
    assert (first20.u_max_v < 10.0).all()
    # no step at a switch larger than the steps of ordinary tracking
    assert (first20.switch_du_v < first20.track_du_max_v).all()


def test_switch_instants_are_those_of_the_reference(first20):
    assert first20.t_switch_force_s.nunique() == 1
    profile = load_profile("brun2000")
    ref = assembly.cycle_reference(profile)
    thr, dt = profile.references.switch.threshold_m, ref.dt
    # to force control at the first sample where y_d reaches the threshold going forward
    k = round(first20.t_switch_force_s.iloc[0] / dt)
    assert ref.y_d[k - 1] < thr <= ref.y_d[k] and ref.v_d[k] > 0
    # back to position control once F_d is at the baseline and y_d, going back, is at or
    # below the threshold
    k = round(first20.t_switch_position_s.iloc[0] / dt)
    assert ref.f_d[k] == pytest.approx(ref.base_n) and ref.y_d[k] <= thr
    assert ref.f_d[k - 1] > ref.base_n or ref.y_d[k - 1] > thr


def test_true_contact_force_is_measured(first20):
    # what the paper could not see: the impact on the rigid structure
    assert (first20.impact_speed_mm_s > 0).all()
    assert (first20.contact_peak_n > 0).all()
    # the load lags F_d by up to static friction while the carriage sticks
    assert (first20.load_mae_n > first20.force_mae_n).all()


def test_a_rigid_walls_stiffness_is_not_measured(first20):
    # 150 N over the ramp deflects a 5e7 N/m wall by 3 um, under the encoder's noise:
    # what the encoder sees moving is noise and the impact's bounce, so no number
    assert first20.stiffness_n_mm.isna().all()


def test_resume_from_snapshot_is_bit_identical():
    from .support.resume import assert_resumes_bit_for_bit

    assert_resumes_bit_for_bit(load_profile("smoke"), 1, 3)


def test_contact_strategy_lands_softer_than_the_papers(first20):
    contact, _ = simulate(load_profile("contact"), 8)
    paper = first20.head(8)
    # the impact the paper could not see: an order of magnitude softer on contact
    assert contact.contact_peak_n.median() < 0.2 * paper.contact_peak_n.median()
    assert contact.impact_speed_mm_s.median() < 2.0
    # the price, stated: while creeping the pneumatic force holds friction, F_d is 0
    assert (contact.force_max_err_n > paper.force_max_err_n).all()
    assert (contact.pos_mae_mm <= 1.6).all() and (contact.u_sat_frac == 0).all()


def test_force_end_release_takes_the_backward_moves_transient_away(first20):
    # the paper's release takes over a backward move already under way (y_d 0.2 mm back,
    # 2.3 m/s2) from a carriage still at the structure, and the transfer transient closes
    # that gap over millimetres; released at the force reference's end, the position law
    # starts the move from rest with the carriage
    profile = load_profile("brun2000")
    profile = apply_checked(profile, {"references.switch.release": "force-end"}, "test")
    released, _ = simulate(profile, 4)
    paper = first20.head(4)
    assert (paper.pos_max_err_mm > 3.0).all() and (released.pos_max_err_mm < 1.5).all()
    assert (released.pos_mae_mm < 0.6 * paper.pos_mae_mm).all()
    assert (released.u_max_v < paper.u_max_v).all() and (released.u_sat_frac == 0).all()
    assert (released.force_max_err_n <= 14.0).all()


@pytest.mark.slow
def test_kernel_matches_a_tight_solve_ivp_loop_on_a_whole_cycle():
    """The first cycle of the paper's benchmark, the kernel against LSODA with located
    stiction events between the same samples (same controller, sensors and noise): every
    statistic, the true contact force and the impact included."""
    from fatigue_bench.campaign.assembly import measuring
    from fatigue_bench.measure.statistics import cycle_statistics

    from .support.reference_loop import reference_cycle

    prof = load_profile("brun2000")
    ours = simulate(prof, 1)[0].iloc[0]
    bench, controller = SimulatedBench(prof), assembly.controller(prof)
    rec = reference_cycle(bench, controller, 1)
    theirs = cycle_statistics(rec, controller.reference, measuring(prof, bench.knows_truth))
    tol = {
        "pos_mae_mm": 0.01,
        "pos_max_err_mm": 0.05,
        "static_err_fwd_mm": 0.005,
        "static_err_bwd_mm": 0.005,
        "force_mae_n": 0.01,
        "force_max_err_n": 0.1,
        "load_mae_n": 0.2,
        "impact_speed_mm_s": 0.1,
        "contact_peak_n": 5.0,
        "u_max_v": 0.05,
    }
    for key, atol in tol.items():
        assert ours[key] == pytest.approx(theirs[key], abs=atol), key
