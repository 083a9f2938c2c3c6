"""Sweep arms: profiles and designs (card, identified) paired on the same drawn plants,
a shift dispersion in the key's own unit, and the per-arm share of passing plants."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from fatigue_bench.profile import load_profile
from fatigue_bench.profile.errors import InputError
from fatigue_bench.sweep.runs import build_variants
from fatigue_bench.sweep.values import parse_dispersion

from .test_profiles import run_cli


def test_arms_meet_the_same_plants_each_at_its_own_nominal():
    base = load_profile("brun2000")
    disp = {
        "plant.mass_kg": parse_dispersion("+-20%"),
        "plant.structure.position_m": parse_dispersion("+-0.002"),
    }
    arms = {"profile": ["brun2000", "specimen"], "design": ["card", "identified"]}
    got = build_variants(base, arms, disp, 5, 3)
    assert len(got) == 20
    for k in range(5):
        group = [v["params"] for v in got[4 * k : 4 * k + 4]]
        assert {(p["profile"], p["design"]) for p in group} == {
            (a, b) for a in arms["profile"] for b in arms["design"]
        }
        assert len({p["plant.mass_kg"] for p in group}) == 1  # one plant for every arm
        pos = {p["plant.structure.position_m"] for p in group}
        assert len(pos) == 1 and abs(pos.pop() - 0.2272) <= 0.002  # a shift, not a fraction
    masses = [got[4 * k]["params"]["plant.mass_kg"] for k in range(5)]
    assert all(17 * 0.8 <= m <= 17 * 1.2 for m in masses) and len(set(masses)) == 5


def test_without_arms_the_draws_are_those_sweeps_always_made():
    base = load_profile("smoke")
    got = build_variants(base, {}, {"bench.mass_kg": parse_dispersion("+-5%")}, 3, 11)
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([11, 8])))
    expected = [17.0 * (1.0 + 0.05 * rng.uniform(-1.0, 1.0)) for _ in range(3)]
    assert [v["params"]["bench.mass_kg"] for v in got] == expected


def test_a_wrong_design_or_shift_is_refused():
    with pytest.raises(InputError, match="one of card, identified"):
        build_variants(load_profile("smoke"), {"design": ["guessed"]}, {}, 1, 1)
    with pytest.raises(InputError, match=r"\+-X"):
        parse_dispersion("+-zero")


@pytest.mark.slow
def test_designed_on_the_identification_the_test_follows_the_structure(tmp_path, capsys):
    out = tmp_path / "sw"
    code, text = run_cli(
        ["sweep", "brun2000", "--cycles", "2", "--vary", "design=card,identified",
         "--disperse", "plant.structure.position_m=+-0.002", "--samples", "2",
         "--out", str(out)],
        capsys,
    )  # fmt: skip
    table = pd.read_parquet(out / "variants.parquet").iloc[:2].set_index("design")  # plant 1
    shifted = table.loc["identified", "plant.structure.position_m"]
    assert table.loc["card", "plant.structure.position_m"] == shifted
    found = json.loads((out / "variants" / "v0002-identify" / "identification.json").read_text())
    est = found["parameters"]["structure.position_m"]["estimate"]
    assert abs(est - shifted) < 5e-5
    prof = (out / "variants" / "v0002" / "profile.yaml").read_text()
    import yaml

    data = yaml.safe_load(prof)
    moved = est - 0.2272
    assert data["references"]["switch"]["threshold_m"] == pytest.approx(0.2268 + moved, abs=2e-6)
    assert data["references"]["position"]["end_m"] == pytest.approx(0.227 + moved, abs=2e-6)
    assert table.loc["identified", "status"] == "completed", text
    # the card the controller was designed on says the plant can follow the moves
    assert table["follows"].all() and (table["u_needed_v"] < 8.0).all()
    assert "design identified: 2 of 2 pass (100%)" in text
    assert "Each profile and design" in (out / "report.html").read_text()


@pytest.mark.slow
def test_a_named_choice_varied_makes_arms_of_its_own_and_its_figure(tmp_path, capsys):
    """A varied key whose values are names (the release) is summarised per value, and its
    figure has a category axis (a named value has no number format)."""
    out = tmp_path / "sw"
    code, text = run_cli(
        ["sweep", "smoke", "--cycles", "1", "--vary",
         "references.switch.release=threshold,force-end",
         "--disperse", "plant.mass_kg=+-5%", "--samples", "2", "--out", str(out)],
        capsys,
    )  # fmt: skip
    assert code in (0, 1) and "Traceback" not in text, text
    for release in ("threshold", "force-end"):
        assert f"references.switch.release {release}:" in text
    assert (out / "figures" / "sweep-references.switch.release.png").stat().st_size > 10_000
