"""Identification on plants whose truth the test knows: the simulated bench (which runs
``plant:``) and the emulated one over the link."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from fatigue_bench.campaign import assembly
from fatigue_bench.control.record import K
from fatigue_bench.identify.run import identify
from fatigue_bench.profile.loader import apply_overrides, load_profile
from fatigue_bench.sim.simulated import SimulatedBench

from .support.cli import cli, start

#: a plant the card does not know (about the spread of the robustness study)
PLANT = {
    "plant.mass_kg": 19.6,
    "plant.friction.viscous_n_s_m": 58.0,
    "plant.friction.coulomb_n": 28.5,
    "plant.valve.c_max_m3_s_pa": 0.86e-8,
    "plant.valve.c_leak_in_m3_s_pa": 2.3e-10,
    "plant.dead_volume_p_m3": 1.7e-5,
    "plant.structure.position_m": 0.2288,
    "plant.structure.stiffness_n_m": 1.3e5,
}
#: the goals: relative error (or metres, for the structure's position)
GOALS = {
    "mass_kg": 0.05,
    "friction.viscous_n_s_m": 0.05,
    "valve.c_max_m3_s_pa": 0.05,
    "structure.stiffness_n_m": 0.05,
    "friction.coulomb_n": 0.10,
}


def _truth(prof, key: str) -> float:
    node = prof.true_bench()
    for part in key.split("."):
        node = getattr(node, part)
    return float(node)


def test_identification_finds_a_plant_the_card_does_not_know():
    prof = apply_overrides(load_profile("specimen", assembly.CHECKS), PLANT, "test",
                           assembly.CHECKS)  # fmt: skip
    found = identify(prof, SimulatedBench)
    est = {e.parameter.key: e for e in found.fit.estimates}
    assert found.fit.converged
    for key, tol in GOALS.items():
        e, truth = est[key], _truth(prof, key)
        assert e.identifiable, key
        assert abs(e.estimate - truth) <= tol * truth, (key, e.estimate, truth)
        assert e.low <= truth <= e.high, (key, e.low, truth, e.high)
    pos = est["structure.position_m"]
    assert abs(pos.estimate - 0.2288) < 5e-4 and pos.identifiable
    # what the card did not know, the card as it was still thinks
    assert est["mass_kg"].prior == 17.0
    # the experiment: at most 120 s, inside the stroke and the safety limits
    rec, safety = found.record, prof.safety
    assert found.experiment.duration_s <= 120.0
    y = rec[:, K.y_meas_m]
    assert safety.position_min_m < y.min() and y.max() < safety.position_max_m
    assert np.nanmax(rec[:, K.load_meas_n]) < 0.5 * prof.references.force.plateau_n
    # the held-out moves: the identified model is nearer the bench than the card
    err = found.validation["errors"]
    assert err["identified"]["pressure_kpa"] < err["card"]["pressure_kpa"]
    # designed on what was found, the simulation still runs the same plant
    designed = found.designed_on()
    assert designed.bench.mass_kg == pytest.approx(19.6, rel=0.05)
    assert designed.true_bench() == prof.true_bench()


def test_identify_writes_a_card_to_run_on_and_says_what_it_could_not_find(tmp_path):
    out = tmp_path / "id"
    r = cli("identify", "brun2000", "--set", "plant.mass_kg=18.5", "--out", str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "not identifiable" in r.stdout and "bench.yaml" in r.stdout
    doc = json.loads((out / "identification.json").read_text())
    assert doc["experiment_s"] <= 120 and doc["converged"]
    stiff = doc["parameters"]["structure.stiffness_n_m"]  # a rigid wall: the encoder sees
    assert not stiff["identifiable"] and stiff["estimate"] == stiff["prior"] == 5.0e7  # none
    mass = doc["parameters"]["mass_kg"]
    assert set(mass) >= {"estimate", "low", "high", "identifiable", "prior"}
    assert mass["low"] <= 18.5 <= mass["high"] and mass["prior"] == 17.0
    record = pd.read_parquet(out / "experiment.parquet")
    assert len(record) == round(doc["experiment_s"] / 1e-3)
    assert (out / "report.html").stat().st_size > 10_000
    card = load_profile(out / "bench.yaml", assembly.CHECKS)
    assert card.bench.mass_kg == pytest.approx(mass["estimate"], rel=1e-5)
    assert card.true_bench().mass_kg == 18.5  # the plant is still the one identified
    assert card.true_bench().friction == load_profile("brun2000").bench.friction


def test_an_unsafe_experiment_is_refused_before_anything_moves(tmp_path):
    out = tmp_path / "id"
    r = cli("identify", "brun2000", "--set", "safety.max_contact_force_n=80", "--out", str(out))
    assert r.returncode == 2, r.stdout + r.stderr
    assert "not below safety.max_contact_force_n" in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()


SHORT = """extends: specimen
name: specimen-short
references:
  position: {start_m: 0.12}   # a short free stroke: the experiment fits in about 30 s
plant:
  mass_kg: 19.0
  friction: {coulomb_n: 28.0}
"""


@pytest.mark.slow
def test_identify_over_the_emulated_link(tmp_path):
    prof = tmp_path / "short.yaml"
    prof.write_text(SHORT)
    emu = start("emulate", str(prof), "--listen", "127.0.0.1:0", "--watchdog-periods", "500")
    try:
        line = emu.stdout.readline()
        assert line.startswith("listening on"), emu.stderr.read()
        port = int(line.rsplit(":", 1)[1])
        out = tmp_path / "id"
        r = cli("identify", str(prof), "--plant", f"udp://127.0.0.1:{port}", "--out", str(out))
        assert r.returncode == 0, r.stdout + r.stderr
    finally:
        emu.kill()
        emu.communicate(timeout=30)
    doc = json.loads((out / "identification.json").read_text())
    assert doc["plant"] == f"udp://127.0.0.1:{port}"
    mass, coulomb = doc["parameters"]["mass_kg"], doc["parameters"]["friction.coulomb_n"]
    assert abs(mass["estimate"] - 19.0) < 0.05 * 19.0 and mass["low"] <= 19.0 <= mass["high"]
    assert abs(coulomb["estimate"] - 28.0) < 0.1 * 28.0
    assert "\nplant:" not in (out / "bench.yaml").read_text()  # a real bench's is its own


@pytest.mark.slow
def test_an_identification_the_bench_stops_ends_in_exit_3_and_keeps_what_was_measured(
    tmp_path,
):
    prof = tmp_path / "short.yaml"
    prof.write_text(SHORT)
    emu = start("emulate", str(prof), "--listen", "127.0.0.1:0", "--watchdog-periods", "500",
                "--supply-drop-after-s", "4")  # fmt: skip
    try:
        line = emu.stdout.readline()
        port = int(line.rsplit(":", 1)[1])
        out = tmp_path / "id"
        r = cli("identify", str(prof), "--plant", f"udp://127.0.0.1:{port}", "--out", str(out))
    finally:
        emu.kill()
        emu.communicate(timeout=30)
    assert r.returncode == 3, r.stdout + r.stderr
    assert "stopped the experiment" in r.stderr and "supply" in r.stderr
    record = pd.read_parquet(out / "experiment.parquet")
    assert 0 < len(record) and record["y_meas_m"].notna().all()
    assert not (out / "bench.yaml").exists()


def test_run_identify_designs_on_what_was_found(tmp_path):
    import yaml

    out = tmp_path / "run"
    r = cli("run", "specimen", "--identify", "--set", "plant.mass_kg=19.5", "--cycles", "1",
            "--out", str(out), "--no-report")  # fmt: skip
    assert r.returncode in (0, 1), r.stdout + r.stderr
    assert (tmp_path / "run-identify" / "bench.yaml").exists()
    assert "designing on the card identified in" in r.stdout
    ran = yaml.safe_load((out / "profile.yaml").read_text())
    assert ran["bench"]["mass_kg"] == pytest.approx(19.5, rel=0.05)
    assert ran["bench"]["mass_kg"] != 19.5  # an estimate, not the truth copied over
    assert ran["plant"]["mass_kg"] == 19.5
    r = cli("run", "--resume", str(out), "--identify")
    assert r.returncode == 2 and "--identify" in r.stderr


def test_a_rigid_wall_landed_on_by_a_creep_is_found_where_it_is(tmp_path):
    """The load-controlled rigid profile's press lands by a creep that touches, leaves and
    touches the wall again: each touch's edges are off the fit (the smoothed load outlasts
    a departure at speed), and the wall, which the encoder does not see yield, is found by
    its position alone, its stiffness kept from the card (before: a negative stiffness,
    and no card to run on)."""
    from fatigue_bench.identify.fit import _runs_edges_off

    rows = np.r_[np.arange(10, 20), np.arange(40, 100)]
    assert list(_runs_edges_off(rows, 5)) == list(range(45, 95))  # the short touch: gone
    prof = apply_overrides(load_profile("load-control"), {"plant.structure.position_m": 0.2280})
    found = identify(prof, SimulatedBench)
    est = {e.parameter.key: e for e in found.fit.estimates}
    assert not est["structure.stiffness_n_m"].identifiable
    assert est["structure.position_m"].identifiable
    assert abs(est["structure.position_m"].estimate - 0.2280) < 5e-5
    found.designed_on()  # a card the controller is designed on
