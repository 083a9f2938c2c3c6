"""Fatigue features: the damage law, failure detection, limit stops, trace schedules."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from fatigue_bench.plant.specimen import (
    damage_increment,
    failure_reason,
    next_damage,
    stiffness,
)
from fatigue_bench.profile.loader import load_profile
from fatigue_bench.store.trace_schedule import traced_cycles

from .test_profiles import run_cli


def test_damage_law_is_kachanov():
    # undamaged, at the reference force: 1 / N_ref per cycle
    assert damage_increment(250.0, 0.0, 250.0, 1000.0, 3.0) == pytest.approx(1e-3)
    # Basquin in the force: twice the force, 2^m the damage
    assert damage_increment(500.0, 0.0, 250.0, 1000.0, 3.0) == pytest.approx(8e-3)
    # the damaged section works harder: (1 / (1 - D))^m
    assert damage_increment(250.0, 0.5, 250.0, 1000.0, 3.0) == pytest.approx(8e-3)
    assert damage_increment(0.0, 0.2, 250.0, 1000.0, 3.0) == 0.0
    # integrating the law at constant force: D = 1 - (1 - (m + 1) N / N_ref)^(1 / (m + 1))
    d, m, nref = 0.0, 3.0, 2000.0
    for _ in range(300):
        d = next_damage(250.0, d, 250.0, nref, m)
    exact = 1 - (1 - (m + 1) * 300 / nref) ** (1 / (m + 1))
    assert d == pytest.approx(exact, rel=0.01)
    assert stiffness(2e5, 0.25) == pytest.approx(1.5e5)
    assert stiffness(2e5, 1.0) > 0


def test_failure_criteria():
    assert failure_reason(0.49, 250, 250, 0.5, 0.2).startswith("specimen failed: stiffness")
    assert failure_reason(0.9, 40, 250, 0.5, 0.2).startswith("specimen failed: it carried")
    assert failure_reason(0.9, 240, 250, 0.5, 0.2) == ""
    assert failure_reason(float("nan"), 240, 250, 0.5, 0.2) == ""


def test_the_ageing_specimens_stated_curve_is_its_damage_laws_life():
    from fatigue_bench.plant.specimen import cycles_to_failure

    prof = load_profile("ageing-specimen")
    curve, law = prof.specimen.sn_curve, prof.bench.structure.damage
    peak = 2.0 * curve.amplitude_n  # R = 0: from no load to twice the amplitude
    life = cycles_to_failure(peak, law.reference_force_n, law.reference_cycles, law.exponent,
                             1.0 - law.failure_stiffness_ratio)  # fmt: skip
    assert curve.cycles == pytest.approx(life, rel=1e-3) and curve.exponent == law.exponent
    assert curve.r_ratio == 0.0


def test_trace_schedules():
    assert traced_cycles(100, "log", []) == {1, 2, 5, 10, 20, 50, 100}
    assert traced_cycles(100, "none", [7], every=25) == {7, 25, 50, 75, 100}
    assert traced_cycles(30, "log", [99]) == {1, 2, 5, 10, 20, 30}


@pytest.fixture(scope="module")
def aged(tmp_path_factory):
    """The bundled ageing specimen, run until it fails."""
    out = tmp_path_factory.mktemp("age") / "run"
    from fatigue_bench.cli.app import main

    with pytest.raises(SystemExit) as exc:
        main(["run", "ageing-specimen", "--out", str(out), "--quiet"])
    assert exc.value.code in (0, 1)
    return out


@pytest.mark.slow
def test_ageing_specimen_runs_until_it_fails(aged):
    summary = json.loads((aged / "summary.json").read_text())
    manifest = json.loads((aged / "manifest.json").read_text())
    end = summary["end"]
    assert end["how"] == "specimen-failure" and manifest["end"] == end
    table = pd.read_parquet(aged / "cycles.parquet")
    assert end["cycle"] == len(table) == table.cycle.iloc[-1] < 2000
    assert f"at cycle {end['cycle']}" in manifest["reason"]
    # the measured stiffness falls with the damage, and failure is when it halves
    ratio = table.stiffness_ratio.to_numpy()
    assert ratio[0] == 1.0 and ratio[-1] < 0.5 <= ratio[-2]
    assert np.all(np.diff(table.damage) > 0)
    k0 = table.stiffness_n_mm.iloc[0]
    assert k0 == pytest.approx(200.0, rel=0.05)  # 2e5 N/m
    # measured stiffness against the simulated truth k0 (1 - D)
    np.testing.assert_allclose(table.stiffness_n_mm[1:], 200 * (1 - table.damage[:-1]), rtol=0.05)
    # Miner's sum against the stated curve (the life to the criterion) is life used: near 1
    # where the specimen failed; the record says so, and against which curve
    record = summary["test_record"]
    assert 0.9 < table.miner_damage.iloc[-1] == record["miner_sum"] < 1.1
    assert record["sn_curve"].startswith("N = 140.6 (S / 125 N)^-3 at R = 0")
    # the cycle it failed at has its trace, and every 50th
    traces = {p.name for p in (aged / "traces").iterdir()}
    assert f"cycle-{end['cycle']:06d}.parquet" in traces and "cycle-000100.parquet" in traces


@pytest.mark.slow
def test_report_shows_the_end_and_the_stiffness(aged):
    from fatigue_bench.outputs.report import build_report

    paths = build_report(aged)
    page = paths["report"].read_text()
    assert "The test ended at cycle" in page and "--resume" not in page.split("</div>")[0]
    assert "stiffness_ratio" in page


@pytest.mark.slow
def test_a_failed_test_is_not_resumed(aged, capsys):
    code, text = run_cli(["run", "--resume", str(aged)], capsys)
    assert code == 2 and "nothing to resume" in text


@pytest.mark.slow
def test_limit_with_stop_action_ends_the_test(tmp_path, capsys):
    prof = tmp_path / "stop.yaml"
    prof.write_text(
        "extends: smoke\nname: stop\ncampaign: {cycles: 10}\nacceptance:\n"
        "  pos_mae_mm: {max: 0.01, action: stop}\n"
    )
    code, text = run_cli(
        ["run", str(prof), "--out", str(tmp_path / "run"), "--quiet", "--no-report"], capsys
    )
    assert code == 1
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["end"]["how"] == "limit-stop" and summary["end"]["cycle"] == 1
    assert "pos_mae_mm" in summary["end"]["reason"] and "ended at cycle 1" in text


def _learning(on: bool):
    from fatigue_bench.campaign.inputs import apply_checked, load_checked

    return apply_checked(load_checked("smoke"), {"control.learning.enabled": on}, "--set")


def test_learning_lowers_the_repeatable_errors():
    from .support.simulate import simulate

    plain, _ = simulate(_learning(False), 8)
    learnt, _ = simulate(_learning(True), 8)
    assert learnt.pos_mae_mm.iloc[0] == plain.pos_mae_mm.iloc[0]  # nothing learnt yet
    assert learnt.pos_mae_mm.iloc[-3:].mean() < 0.8 * plain.pos_mae_mm.iloc[-3:].mean()
    assert learnt.force_mae_n.iloc[-3:].mean() < plain.force_mae_n.iloc[-3:].mean()
    assert (learnt.u_sat_frac == 0).all()


def test_learning_resumes_bit_for_bit():
    from .support.resume import assert_resumes_bit_for_bit

    assert_resumes_bit_for_bit(_learning(True), 2, 4)


def test_learning_rule_moves_the_feedback_into_the_feed_forward():
    from fatigue_bench.control.learning import learn

    mode = np.zeros(1000)
    u_fb = np.full(1000, 0.4)
    u_ff = learn(np.zeros(1000), u_fb, mode, gain=0.5, filter_hz=10, dt=1e-3, forget=0.0)
    np.testing.assert_allclose(u_ff, 0.2, atol=1e-9)  # a constant passes the low-pass
    noisy = np.random.default_rng(0).standard_normal(1000)
    assert np.std(learn(np.zeros(1000), noisy, mode, 1.0, 10, 1e-3)) < 0.25  # noise kept out


def test_what_is_learnt_at_a_segments_start_follows_the_feedback_around_it():
    """The first sample of a cycle has not felt the feed-forward learnt there (one period's
    delay): the feedback answers a push there from the next samples on. What is learnt at
    the start must follow those, not the first sample (else it grows without bound)."""
    from fatigue_bench.control.learning import learn

    u_fb = np.zeros(1000)
    u_fb[0], u_fb[1:40] = 0.3, -5.0  # a late answer to too much feed-forward at the start
    inc = learn(np.zeros(1000), u_fb, np.zeros(1000), gain=1.0, filter_hz=10, dt=1e-3)
    assert (inc[:20] < -1.0).all()


def test_both_benches_age_the_specimen_by_the_same_contacts():
    """The simulated bench feels a cycle's record at once, the emulator sample by sample:
    the same load cycles (one per contact, its peak), the same damage, whatever the batch
    boundaries cut (a contact open at a cycle's end carries its peak over)."""
    from fatigue_bench.plant.specimen import AgeingSpecimen, next_damage

    rng = np.random.default_rng(7)
    f = np.zeros(3000)
    for start in rng.integers(0, 2900, 25):
        f[start : start + rng.integers(1, 60)] = rng.uniform(10, 300)
    law = (2.0e5, 250.0, 600.0, 5.0)
    batch, sample = AgeingSpecimen(True, *law), AgeingSpecimen(True, *law)
    cuts = np.sort(rng.integers(0, f.size, 12))
    for part in np.split(f, cuts):
        batch.feel(part)
    for x in f:
        sample.feel_one(x)
    assert batch.damage == sample.damage > 0 and batch.peak == sample.peak
    # one contact, one load cycle at its peak
    one = AgeingSpecimen(True, *law)
    one.feel(np.r_[0.0, 100.0, 250.0, 120.0, 0.0, 0.0])
    assert one.damage == next_damage(250.0, 0.0, 250.0, 600.0, 5.0)
    # a graze at release (below the omission level) is not a load cycle
    assert not one.feel(np.r_[0.0, 0.008, 0.0]) and one.damage == next_damage(
        250.0, 0.0, 250.0, 600.0, 5.0
    )
    off = AgeingSpecimen(False, *law)
    assert not off.feel(f) and off.damage == 0.0 and off.stiffness_n_m == 2.0e5


def test_load_cycles_within_a_contact_age_the_specimen_as_they_close():
    """A waveform's load cycles within one contact count by rainflow as they close, each
    a cycle of its range; the residue at the release (rest -> peak -> rest) is one cycle
    of the peak; a ripple below the hysteresis is no cycle. Both benches, any batch cut,
    and a snapshot taken mid-contact carry on alike."""
    from fatigue_bench.plant.specimen import AgeingSpecimen, next_damage

    law = (2.0e5, 250.0, 600.0, 3.0)

    def through(*levels: float) -> np.ndarray:
        pairs = zip(levels, levels[1:], strict=False)
        return np.concatenate([np.linspace(a, b, 101)[1:] for a, b in pairs])

    f = np.r_[0.0, through(0.0, 250.0, 25.0, 250.0, 25.0, 250.0, 0.0), 0.0, 0.0]
    want = 0.0
    for r in (225.0, 225.0, 250.0):  # two load cycles as they close, then the residue
        want = next_damage(r, want, *law[1:])
    one = AgeingSpecimen(True, *law)
    assert one.feel(f) and one.damage == want
    part = AgeingSpecimen(True, *law)
    part.feel(f[:150])  # the ramp and the first peak: nothing closed yet
    assert part.damage == 0.0 and part.peak == 250.0
    part.feel(f[150:350])  # the first valley and the next peak: one load cycle closed
    assert part.damage == next_damage(225.0, 0.0, *law[1:])
    resumed = AgeingSpecimen(True, *law)
    resumed.restore(part.snapshot())
    resumed.feel(f[350:])
    sample = AgeingSpecimen(True, *law)
    for x in f:
        sample.feel_one(x)
    assert resumed.damage == sample.damage == want
    # the load loop's ripple, +-2 N, is no load cycle: one cycle of the contact's peak
    t = np.arange(2000) * 1e-3
    plateau = 250.0 + 2.0 * np.sin(2 * np.pi * 37 * t)
    plain = AgeingSpecimen(True, *law)
    plain.feel(np.r_[0.0, through(0.0, 250.0), plateau, through(250.0, 0.0), 0.0])
    assert plain.damage == next_damage(float(plateau.max()), 0.0, *law[1:])
