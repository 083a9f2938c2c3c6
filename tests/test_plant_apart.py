"""A plant apart from the model: ``plant:`` is the bench the simulation and the emulator
run; the controller, its design and its tables see only ``bench:``."""

import json

import numpy as np
import pandas as pd
import pytest

from fatigue_bench.campaign import assembly
from fatigue_bench.campaign.session import profile_hash, sealed_profile
from fatigue_bench.profile.dump import dump_profile
from fatigue_bench.profile.errors import InputError
from fatigue_bench.profile.loader import apply_overrides, load_profile
from fatigue_bench.sim.served import ServedPlant
from fatigue_bench.sim.simulated import SimulatedBench
from fatigue_bench.sweep.runs import build_variants
from fatigue_bench.sweep.values import parse_dispersion

from .support.cli import cli
from .support.simulate import simulate

PLANT = """extends: brun2000
plant:
  mass_kg: 19
  friction:
    coulomb_n: 30
    static_n: 40
"""


def _write(tmp_path, text, name="p.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_plant_lays_its_keys_over_the_card_and_the_controller_sees_the_card(tmp_path):
    prof = load_profile(_write(tmp_path, PLANT), assembly.CHECKS)
    plant = prof.true_bench()
    assert (plant.mass_kg, plant.friction.coulomb_n, plant.friction.static_n) == (19, 30, 40)
    assert plant.friction.viscous_n_s_m == prof.bench.friction.viscous_n_s_m  # not stated
    assert (prof.bench.mass_kg, prof.bench.friction.coulomb_n) == (17.0, 25.0)
    assert prof.plant_differences() == {
        "mass_kg": (17.0, 19.0),
        "friction.coulomb_n": (25.0, 30.0),
        "friction.static_n": (35.0, 40.0),
    }
    # both benches run the plant; the controller and the references are the card's
    assert SimulatedBench(prof).bench.mass_kg == 19.0
    assert ServedPlant(prof, 0.0).bench.coulomb_n == 30.0
    assert assembly.controller(prof).bench.mass_kg == 17.0
    assert any("differs from the card" in n for n in assembly.profile_notes(prof))
    # the resolved profile keeps what plant: states, and loads back to the same profile
    again = load_profile(_write(tmp_path, dump_profile(prof), "again.yaml"))
    assert again.plant == prof.plant and again.true_bench() == plant


def test_without_a_plant_nothing_changes():
    prof = load_profile("brun2000")
    assert prof.plant is None and prof.true_bench() is prof.bench
    assert prof.plant_differences() == {}
    assert "plant" not in dump_profile(prof).splitlines()[0:400]
    assert not any(k.startswith("plant") for k in sealed_profile(prof))


def test_a_plant_equal_to_its_card_runs_bit_identical_records():
    prof = load_profile("brun2000")
    card = prof.bench.model_dump()
    stated = {"plant.mass_kg": card["mass_kg"],
              "plant.friction.coulomb_n": card["friction"]["coulomb_n"]}  # fmt: skip
    same = apply_overrides(prof, stated)
    assert same.plant is not None and same.plant_differences() == {}
    assert profile_hash(same) != profile_hash(prof)  # a stated plant is part of the seal
    a, _ = simulate(prof, 2)
    b, _ = simulate(same, 2)
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_a_heavier_slower_plant_is_what_the_simulation_runs():
    prof = load_profile("brun2000")
    other = apply_overrides(prof, {"plant.mass_kg": 21.0, "plant.valve.c_max_m3_s_pa": 0.8e-8})
    a, _ = simulate(prof, 1)
    b, _ = simulate(other, 1)
    # the controller, designed on the card, follows the weaker plant worse
    assert b["pos_mae_mm"][0] > a["pos_mae_mm"][0]
    assert b["u_sat_frac"][0] >= a["u_sat_frac"][0]


def test_a_plant_key_the_bench_does_not_have_is_refused_at_its_line(tmp_path):
    path = _write(tmp_path, "extends: brun2000\nplant:\n  friction:\n    columb_n: 30\n")
    r = cli("validate", str(path))
    assert r.returncode == 2, r.stdout + r.stderr
    assert f"{path}:4:5" in r.stderr and "plant.friction.columb_n" in r.stderr
    assert "Did you mean 'coulomb_n'" in r.stderr and "Traceback" not in r.stderr


def test_a_plant_that_is_no_bench_is_refused_at_its_line(tmp_path):
    path = _write(tmp_path, "extends: brun2000\nplant:\n  friction:\n    coulomb_n: 50\n")
    with pytest.raises(InputError) as exc:
        load_profile(path, assembly.CHECKS)
    (problem,) = exc.value.problems
    assert (problem.path, problem.line) == ("plant.friction", 3)
    assert "static_n (35.0 N) must be at least coulomb_n (50.0 N)" in problem.message
    with pytest.raises(InputError, match="plant.mass_kg"):
        apply_overrides(load_profile("brun2000"), {"plant.mass_kg": -1.0})
    with pytest.raises(InputError, match="'mass' is not a key of plant"):
        apply_overrides(load_profile("brun2000"), {"plant.mass": 1.0})


def test_a_study_disperses_the_plant_around_the_card():
    prof = load_profile("brun2000")
    disperse = {"plant.friction.coulomb_n": parse_dispersion("+-20%")}
    variants = build_variants(prof, {}, disperse, 40, 7)
    drawn = np.array([v["params"]["plant.friction.coulomb_n"] for v in variants])
    assert drawn.min() >= 20.0 and drawn.max() <= 30.0 and drawn.std() > 1.0
    one = apply_overrides(prof, variants[0]["params"])
    assert one.bench.friction.coulomb_n == 25.0
    assert one.true_bench().friction.coulomb_n == drawn[0]


def test_the_run_folder_and_its_report_say_where_the_plant_differs(tmp_path):
    path = _write(tmp_path, PLANT)
    out = tmp_path / "run"
    r = cli("run", str(path), "--cycles", "1", "--out", str(out), "--no-report")
    assert r.returncode in (0, 1), r.stdout + r.stderr
    assert "the plant differs from the card in mass_kg" in " ".join(r.stderr.split())
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["plant_differs"]["friction.coulomb_n"] == [25.0, 30.0]
    r = cli("report", str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "friction.coulomb_n 25 -> 30 (+20.0%)" in (out / "summary.md").read_text()
    page = (out / "report.html").read_text()
    assert "The plant apart from the card" in page and "+11.8%" in page
