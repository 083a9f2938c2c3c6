"""Load control: the design on the linear model, the soft landing, honest verdicts."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.signal import lsim

from fatigue_bench.campaign import assembly
from fatigue_bench.campaign.inputs import apply_checked, load_checked
from fatigue_bench.control.load_design import load_gains, load_loop_model, load_loop_poles
from fatigue_bench.control.record import K
from fatigue_bench.plant.params import BenchParams

from .support.simulate import simulate


def _poly_poles(profile) -> np.ndarray:
    """The same loop built from its transfer functions (numpy polynomials), independently
    of the state-space model: inner loop lam/(s+lam), carriage (1)/(m s^2 + c s + k) from
    the pneumatic force to the deflection, load = (c_s s + k_s) x, the PI and damping."""
    bp = BenchParams.from_bench(profile.bench)
    lam = 2 * math.pi * profile.control.force.bandwidth_hz
    g = load_gains(assembly.control_config(profile), bp)
    m, ks, cs = bp.mass_kg, bp.structure_stiffness_n_m, bp.structure_damping_n_s_m
    c = bp.viscous_n_s_m + cs
    P = np.polynomial.Polynomial
    s = P([0, 1])
    # F_cmd = (kp + ki/s) (F_d - F_load) - D s x ; F_eq7 = lam/(s+lam) F_cmd ;
    # x (m s^2 + c s + k) = F_eq7 ; characteristic polynomial of the loop, times s (s+lam):
    mech = m * s**2 + c * s + ks
    load = cs * s + ks
    char = s * (s + lam) * mech + lam * ((g.k_p * s + g.k_i) * load + g.damping_n_s_m * s**2)
    return np.sort_complex(char.roots())


@pytest.mark.parametrize("name", ["specimen", "load-control"])
def test_the_load_loop_poles_on_the_linear_model(name):
    prof = load_checked(name)
    bp = BenchParams.from_bench(prof.bench)
    poles = np.sort_complex(load_loop_poles(assembly.control_config(prof), bp))
    np.testing.assert_allclose(poles, _poly_poles(prof), rtol=1e-6)  # two derivations agree
    assert np.all(poles.real < 0)  # the bundled designs are stable on the model
    damping = -poles.real / np.abs(poles)
    if name == "specimen":
        # the slow pole, the integral's, is where the profile asks (K_i scaled by 1 + K_p;
        # the derivation holds below the inner loop, which the specimen's 80 Hz is)
        slow = np.abs(poles).min()
        assert slow == pytest.approx(2 * math.pi * prof.control.force.load_bandwidth_hz, rel=0.2)
        assert damping.min() > 0.15  # its 17 Hz mode, damped by the loop
    else:  # a rigid wall's own mode (270 Hz) is beyond the force loop: it keeps its damping
        assert damping.min() > 0.03


def test_the_load_follows_the_reference_with_no_steady_error_on_the_model():
    prof = load_checked("specimen")
    a, b = load_loop_model(assembly.control_config(prof), BenchParams.from_bench(prof.bench))
    ks, cs = prof.bench.structure.stiffness_n_m, prof.bench.structure.damping_n_s_m
    c_out = np.array([0.0, ks, cs, 0.0])
    t = np.linspace(0, 2.0, 4001)
    ramp = np.clip(t / prof.references.force.ramp_up_s, 0, 1) * 250.0  # the profile's ramp
    _, y, _ = lsim((a, b[:, None], c_out[None, :], np.zeros((1, 1))), ramp, t)
    assert y[-1] == pytest.approx(250.0, rel=1e-3)  # integral action: no steady error
    assert np.max(y) < 250.0 * 1.05  # and the end of the ramp does not ring far over


@pytest.fixture(scope="module")
def landed():
    return simulate(load_checked("load-control"), 3)


def test_the_soft_landing_starts_the_load_at_the_sensed_contact(landed):
    table, loop = landed
    rec, ref = loop.record, loop.controller.reference
    mode = rec[:, K.mode]
    k_sw = int(np.argmax(mode > 0.5))
    # in position control until the load cell senses the contact, then the load phase
    # begins from the load sensed then: no step in the load reference
    assert k_sw > ref.k_switch_force  # later than the paper's threshold: it landed
    detect = loop.profile.references.switch.contact_detect_n
    assert rec[k_sw, K.load_meas_n] > detect
    assert rec[k_sw, K.f_ref_n] == pytest.approx(rec[k_sw, K.load_meas_n])
    assert np.all(np.diff(rec[k_sw : k_sw + 500, K.f_ref_n]) > 0)  # and ramps up from there
    # the creep lands softly on the rigid wall
    assert (table.impact_speed_mm_s < 3).all() and (table.contact_peak_n < 60).all()
    assert (table.load_mae_n < 5).all() and (table.pos_mae_mm < 1.6).all()


def test_a_carriage_at_rest_past_the_moves_end_is_crept_on_from_where_it_stopped():
    """On a bench whose sliding friction is nearly its static friction (29.2 N against
    30.7 N, ``tests/data/landing-past.yaml``, a plant of the robustness study) the carriage
    comes to rest past the move's end pushed below the sliding friction. Pulled back to the
    move's end by the creep, its push fell to -12 N and the creep ran out of its wait: the
    first landing was force control's step on to the wall (147 N). Crept on from where it
    stopped, it lands softly."""
    from pathlib import Path

    prof = load_checked(str(Path(__file__).parent / "data" / "landing-past.yaml"))
    table, loop = simulate(prof, 1)
    rec, ref = loop.record, loop.controller.reference
    k_force = int(np.argmax(rec[:, K.mode] > 0.5))
    wait = round(prof.references.force.wait_s / prof.control.sample_period_s)
    assert k_force < ref.k_switch_force + wait  # landed within the wait, on the load cell
    assert table.contact_peak_n.iloc[0] < 25.0 and table.load_mae_n.iloc[0] < 2.5


def test_the_pressure_estimate_and_the_true_load_part_under_load_control(landed):
    """What the paper measured (Eq. 7) is not what the structure feels: under load control
    the load is right, and the pressure estimate carries the friction the loop compensates."""
    table, _ = landed
    assert (table.load_mae_n < 5).all() and (table.force_mae_n > 15).all()


def test_the_worst_of_a_signed_statistic_is_its_largest_magnitude():
    from fatigue_bench.campaign.runner import worse
    from fatigue_bench.store.summary import aggregates

    t = pd.DataFrame({"cycle": [1, 2, 3], "static_err_bwd_mm": [-0.02, -0.08, 0.05]})
    a = aggregates(t)["static_err_bwd_mm"]
    assert a["max"] == 0.05 and a["worst"] == -0.08 and a["cycle_of_worst"] == 2
    assert worse("static_err_bwd_mm", -0.08, 0.05) and not worse("static_err_bwd_mm", 0.01, -0.02)
    assert worse("pos_mae_mm", 0.5, 0.4) and not worse("pos_mae_mm", float("nan"), 0.4)


def test_a_profile_with_no_limits_says_nothing_was_judged(tmp_path, capsys):
    from fatigue_bench.campaign.session import new_run
    from fatigue_bench.cli.run_display import report_outcome
    from fatigue_bench.outputs.report import build_report
    from fatigue_bench.sim.simulated import SimulatedBench

    f = tmp_path / "free.yaml"
    f.write_text("name: free\nbench: {}\nreferences: {}\ncampaign: {cycles: 1}\n")
    prof = load_checked(f)
    assert prof.acceptance == {}
    out = new_run(prof, SimulatedBench, out=tmp_path / "run").run()
    assert out.status == "completed" and out.verdict["judged"] is False
    report_outcome(out, prof, quiet=True)
    text = capsys.readouterr().out
    assert "nothing judged" in text and "every cycle passed" not in text
    assert "nothing judges it" in text  # and what the structure felt
    paths = build_report(tmp_path / "run")
    html = paths["report"].read_text()
    assert "nothing judged" in html and "every cycle passed" not in html


def test_the_papers_column_is_for_the_papers_benchmark_only():
    from fatigue_bench.campaign.notes import is_paper_benchmark

    assert is_paper_benchmark(load_checked("brun2000")) and is_paper_benchmark(
        load_checked("smoke")
    )
    for name in ("specimen", "load-control", "contact", "learning"):
        assert not is_paper_benchmark(load_checked(name)), name
    changed = apply_checked(load_checked("smoke"), {"references.force.plateau_n": 200.0}, "--set")
    assert not is_paper_benchmark(changed)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["specimen", "load-control"])
def test_a_load_controlled_cycle_matches_a_tight_solve_ivp_loop(name):
    """The first cycle of a soft-landing profile, as bundled (one RK4 step a period in
    free motion), the kernel against LSODA with located stiction events between the same
    samples (same controller, sensors, noise): the statistics of the load and of the
    position within the tolerances of the paper's benchmark, the landing's speed and
    contact peak within 2 % (measured: 0.01 % and 0.3 % at most)."""
    from fatigue_bench.campaign.assembly import measuring
    from fatigue_bench.measure.statistics import cycle_statistics
    from fatigue_bench.sim.simulated import SimulatedBench

    from .support.reference_loop import reference_cycle

    prof = load_checked(name)
    ours = simulate(prof, 1)[0].iloc[0]
    bench, controller = SimulatedBench(prof), assembly.controller(prof)
    # the creep on a 10 um encoder turns a drift of nanometres into another landing: at
    # rtol 1e-9 the reference itself lands on the specimen 2.6 % slower than at 1e-10,
    # where 1e-11 agrees with it to 0.01 %
    rec = reference_cycle(bench, controller, 1, rtol=1e-10)
    theirs = cycle_statistics(rec, controller.reference, measuring(prof, bench.knows_truth))
    tol = {
        "pos_mae_mm": 0.01,
        "pos_max_err_mm": 0.05,
        "static_err_fwd_mm": 0.005,
        "static_err_bwd_mm": 0.005,
        "load_mae_n": 0.2,
        "load_max_err_n": 1.0,
        "force_peak_n": 1.0,
        # the largest command is a maximum over a signal with the encoder's counts in
        # it, in the move back after the release: on the rigid structure even ten RK4
        # steps a period give 7.279 V against the reference's 7.373 V, on the specimen
        # 7.795 V against 7.689 V (the load phase's largest command is 3.3 V)
        "u_max_v": 0.15,
    }
    for key, atol in tol.items():
        assert ours[key] == pytest.approx(theirs[key], abs=atol), key
    for key in ("impact_speed_mm_s", "contact_peak_n"):
        assert ours[key] == pytest.approx(theirs[key], rel=0.02), key


def _ageing(follow: bool, cycles: int):
    from fatigue_bench.campaign.inputs import apply_checked, load_checked

    # the ageing specimen sped up: a tenth of its life, so that it softens within cycles
    over = {"control.force.follow_stiffness": follow, "campaign.cycles": cycles,
            "bench.structure.damage.reference_cycles": 20}  # fmt: skip
    return apply_checked(load_checked("ageing-specimen"), over, "--set")


def test_the_load_loop_follows_the_stiffness_each_cycle_measured():
    from fatigue_bench.campaign.loop import CycleLoop
    from fatigue_bench.control.layout import C
    from fatigue_bench.sim.simulated import SimulatedBench

    prof = _ageing(True, 4)
    loop = CycleLoop(prof, SimulatedBench(prof))
    card = prof.bench.structure.stiffness_n_m
    assert loop.controller.c[C.l_ks] == card
    for n in range(1, 5):
        stats = loop.run_cycle(n)
        # what the law divides a ramp's rate by is the slope this cycle measured
        assert loop.controller.c[C.l_ks] == pytest.approx(stats["stiffness_n_mm"] * 1e3)
    assert stats["stiffness_ratio"] < 0.9  # it has softened, and the loop went with it
    assert loop.controller.c[C.l_ks] < 0.9 * card
    fixed = CycleLoop(_ageing(False, 4), SimulatedBench(_ageing(False, 4)))
    fixed.run_cycle(1)
    assert fixed.controller.c[C.l_ks] == card  # off: the card's, whatever was measured


def test_a_followed_stiffness_resumes_bit_for_bit():
    from .support.resume import assert_resumes_bit_for_bit

    assert_resumes_bit_for_bit(_ageing(True, 4), 2, 4)
