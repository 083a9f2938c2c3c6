"""``design`` and ``simulate`` end to end."""

from __future__ import annotations

import json
import math

import pandas as pd
import pytest

from fatigue_bench.campaign import assembly
from fatigue_bench.campaign.inputs import load_checked as load_profile

from .test_profiles import run_cli


def test_design_json_has_the_linear_model_and_the_bench(capsys):
    code, out = run_cli(["design", "brun2000", "--json"], capsys)
    assert code == 0
    rep = json.loads(out)
    for key in (
        "omega_ol_rad_s",
        "zeta_ol",
        "b_m_s3_v",
        "tau_p_s",
        "tau_n_s",
        "p_p_eq_pa",
        "p_n_eq_pa",
        "bench",
    ):
        assert key in rep
    assert rep["omega_ol_rad_s"] / 2 / math.pi == pytest.approx(2.5, rel=0.03)
    assert rep["bench"]["mass_kg"] == 17.0
    assert rep["bench"]["area_p_m2"] == pytest.approx(1.2566e-3, rel=1e-4)
    assert rep["bench"]["area_n_m2"] == pytest.approx(1.0556e-3, rel=1e-4)


def test_design_table(capsys):
    code, out = run_cli(["design", "smoke"], capsys)
    assert code == 0
    assert "omega_ol" in out and "2.56 Hz" in out


@pytest.mark.parametrize("threshold", [0.2265, 0.2268])
def test_design_names_the_force_at_the_switch(threshold):
    """Near the end of the triangular-acceleration move, with tau the time left:
    s = j tau^3/6 to go, v = j tau^2/2, a = -j tau. The pneumatic force that following
    the reference takes is M a + F_c + f_v v; it is zero where tau solves
    f_v j/2 tau^2 - M j tau + F_c = 0."""
    from fatigue_bench.plant.params import BenchParams
    from fatigue_bench.profile.loader import apply_overrides
    from fatigue_bench.references.switching import switch_report

    profile = apply_overrides(
        load_profile("brun2000"), {"references.switch.threshold_m": threshold}
    )
    sw = switch_report(assembly.cycle_config(profile), BenchParams.from_bench(profile.bench))
    m, fc, fv = 17.0, 25.0, 70.0
    j = 5.8**2 / 0.48
    tau = (6 * (0.227 - threshold) / j) ** (1 / 3)
    assert sw["force_to_follow_n"] == pytest.approx(
        m * -j * tau + fc + fv * j * tau**2 / 2, abs=1.0
    )
    # the switch is the first sample at or past the threshold: at most one period's travel
    past = (0.2272 - threshold) - sw["gap_to_structure_m"]
    assert 0.0 <= past <= sw["v_d_m_s"] * 1e-3
    tau0 = (m * j - math.sqrt((m * j) ** 2 - 2 * fv * j * fc)) / (fv * j)
    assert sw["force_neutral_threshold_m"] == pytest.approx(0.227 - j * tau0**3 / 6, abs=1.5e-5)


@pytest.mark.slow
def test_simulate_writes_the_response(tmp_path, capsys):
    inp = tmp_path / "u.csv"
    inp.write_text("t_s,u_v\n0,0\n0.1,3\n0.8,-3\n1.5,0\n")
    out = tmp_path / "out.csv"
    code, text = run_cli(
        ["simulate", "brun2000", "--input", str(inp), "--out", str(out), "--y0-m", "-0.1"], capsys
    )
    assert code == 0, text
    df = pd.read_csv(out)
    for col in (
        "t_s",
        "u_v",
        "y_m",
        "v_m_s",
        "p_p_pa",
        "p_n_pa",
        "contact_force_n",
        "y_meas_m",
        "p_p_meas_pa",
        "p_n_meas_pa",
        "load_meas_n",
    ):
        assert col in df
    assert len(df) == 1501
    assert df.y_m.iloc[0] == -0.1
    assert df.u_v.iloc[150] == 3.0 and df.u_v.iloc[900] == -3.0  # held between samples
    assert df.y_m.max() > 0.0  # it moved


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ("t,u\n0,1\n", "missing column"),
        ("t_s,u_v\n0,1\n0.1,abc\n", ":3:"),
        ("t_s,u_v\n0,1\n0.2,1\n0.1,2\n", "does not increase"),
        ("", "is empty"),
        ("t_s,u_v\n", "no samples"),
        ("t_s,u_v\n0,1\n0.1,-10.5\n", ":3:1: field 'u_v': u_v = -10.5 V is beyond"),
    ],
)
def test_simulate_bad_input_csv(tmp_path, capsys, content, expected):
    inp = tmp_path / "u.csv"
    inp.write_text(content)
    code, text = run_cli(
        ["simulate", "brun2000", "--input", str(inp), "--out", str(tmp_path / "o.csv")], capsys
    )
    assert code == 2
    assert expected in text and "Traceback" not in text


def test_simulate_start_outside_stroke(tmp_path, capsys):
    inp = tmp_path / "u.csv"
    inp.write_text("t_s,u_v\n0,0\n0.1,0\n")
    code, text = run_cli(
        [
            "simulate",
            "brun2000",
            "--input",
            str(inp),
            "--out",
            str(tmp_path / "o.csv"),
            "--y0-m",
            "0.4",
        ],
        capsys,
    )
    assert code == 2 and "outside the stroke" in text


def test_validate_warns_when_the_switch_alone_breaks_the_force_limit(tmp_path, capsys):
    paper = tmp_path / "paper.yaml"
    paper.write_text("extends: brun2000\nname: t\nreferences:\n  switch: {threshold_m: 0.2265}\n")
    code, out = run_cli(["validate", "brun2000", str(paper), "contact"], capsys)
    assert code == 0  # a warning, not an error: the profile is valid
    notes = [line for line in out.splitlines() if "note:" in line]
    assert len(notes) == 2
    assert "226.50 mm" in notes[0] and "-13.0 N" in notes[0] and "226.89 mm" in notes[0]
    assert "contact strategy" in notes[1] and "F_c = 25 N" in notes[1]


@pytest.mark.parametrize(
    "args, expected",
    [
        (["emulate", "smoke", "--listen", "127.0.0.1:99999"], "port 99999 is not 0-65535"),
        (["emulate", "smoke", "--listen", "nohost"], "'nohost': not HOST:PORT"),
        (["run", "smoke", "--plant", "udp://h:70000"], "'udp://h:70000': port 70000 is not 1"),
        (["run", "smoke", "--plant", "udp://h"], "'udp://h': not HOST:PORT"),
    ],
)
def test_a_bad_address_exits_2(args, expected, capsys):
    code, text = run_cli(args, capsys)
    assert code == 2 and expected in text and "Traceback" not in text, text
