"""Profiles: bundled ones validate, broken ones give exit 2 with a message a person can act on."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from fatigue_bench.campaign.inputs import load_checked as load_profile
from fatigue_bench.cli.app import main
from fatigue_bench.cli.profile_reference import END, START, profile_reference_markdown
from fatigue_bench.profile import InputError, bundled_profiles, dump_profile

ROOT = Path(__file__).resolve().parents[1]
BASE = "extends: brun2000\nname: t\n"
ROOT_MIN = "name: t\nbench: {}\nreferences: {}\ncampaign: {}\n"


def run_cli(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    out = capsys.readouterr()
    return exc.value.code, out.out + out.err


def test_bundled_profiles_validate(capsys):
    names = set(bundled_profiles())
    assert {"brun2000", "smoke", "specimen"} <= names
    code, out = run_cli(
        ["validate", *sorted(str(p) for p in (ROOT / "profiles").glob("*.yaml"))], capsys
    )
    assert code == 0, out
    assert out.count("ok ") == len(names)


def test_show_prints_complete_resolved_profile(capsys):
    code, out = run_cli(["show", str(ROOT / "profiles" / "smoke.yaml")], capsys)
    assert code == 0
    data = yaml.safe_load(out)
    assert data["campaign"]["cycles"] == 3  # from smoke
    assert data["references"]["force"]["plateau_n"] == 250.0  # from brun2000
    assert data["bench"]["valve"]["natural_frequency_hz"] == 200.0  # schema default
    assert data["bench"]["sensors"]["pressure_noise_pa"] == 1000.0
    # the dump is itself a valid root profile that resolves to the same thing
    assert yaml.safe_load(dump_profile(load_profile("smoke"))) == data


def test_brun2000_is_the_paper_benchmark():
    p = load_profile("brun2000")
    assert p.campaign.cycles == 1000
    pos = p.references.position
    assert (pos.start_m, pos.end_m, pos.v_max_m_s, pos.a_max_m_s2) == (-0.227, 0.227, 0.48, 5.8)
    assert pos.j_max_m_s3 == pytest.approx(5.8**2 / 0.48)
    # within the paper's "equal or higher to +226.5 mm", tuned (studies/threshold.yaml)
    assert p.references.switch.threshold_m == 0.2268
    f = p.references.force
    assert (f.wait_s, f.ramp_up_s, f.hold_s, f.ramp_down_s, f.plateau_n) == (
        0.4,
        0.5,
        0.5,
        0.5,
        250,
    )
    assert p.control.sample_period_s == 0.001
    assert p.bench.structure.kind == "rigid"
    assert load_profile("specimen").bench.structure.kind == "specimen"


def test_extends_by_relative_path_overrides_only_what_differs(tmp_path):
    (tmp_path / "base.yaml").write_text(BASE + "campaign: {cycles: 7, seed: 5}\n")
    (tmp_path / "child.yaml").write_text("extends: base.yaml\nname: c\ncampaign: {cycles: 9}\n")
    p = load_profile(tmp_path / "child.yaml")
    assert (p.name, p.campaign.cycles, p.campaign.seed) == ("c", 9, 5)


def test_readme_profile_reference_is_current():
    text = (ROOT / "docs" / "profile-reference.md").read_text()
    generated = text[text.index(START) : text.index(END) + len(END)]
    assert generated == profile_reference_markdown(), (
        "docs/profile-reference.md is stale: run "
        "python -m fatigue_bench.cli.profile_reference docs/profile-reference.md"
    )


def test_several_errors_are_reported_together(tmp_path):
    f = tmp_path / "many.yaml"
    f.write_text(BASE + "bench:\n  mas_kg: 3\n  stroke_m: -1\ncampaign: {cycles: 0}\n")
    with pytest.raises(InputError) as exc:
        load_profile(f)
    paths = {p.path for p in exc.value.problems}
    assert {"bench.mas_kg", "bench.stroke_m", "campaign.cycles"} <= paths
    assert all(p.line > 0 for p in exc.value.problems)


def test_the_physics_comes_in_the_same_round_as_the_schema(tmp_path):
    """Issue 32, item 10: a refused value and a stroke the references leave are said
    together, not the second after the first is fixed; a value the schema refused is
    not judged again at its default."""
    f = tmp_path / "phys.yaml"
    f.write_text(
        "extends: smoke\nname: phys\nbench:\n  structure: {position_m: 0.6}\n"
        "references:\n  position: {end_m: 0.4, v_max_m_s: -1}\n  force: {plateau_n: 5000}\n"
    )
    with pytest.raises(InputError) as exc:
        load_profile(f)
    paths = [p.path for p in exc.value.problems]
    assert sorted(paths) == [
        "bench.structure.position_m",
        "references.force.plateau_n",
        "references.position.end_m",
        "references.position.v_max_m_s",
    ]
    from fatigue_bench.campaign.inputs import apply_checked

    with pytest.raises(InputError) as exc:
        wrong = {"references.position.v_max_m_s": -1, "references.force.plateau_n": 5000}
        apply_checked(load_profile("smoke"), wrong, "--set")
    assert {p.path for p in exc.value.problems} == set(wrong)


# (name, file content or a marker, substrings the message must contain)
BROKEN = [
    ("empty", "", ["is empty"]),
    ("only-comments", "# nothing here\n", ["is empty"]),
    ("unclosed-flow", "name: [\n", ["YAML syntax error", ":2:"]),
    ("bad-indent", "name: x\n bench: {}\n  references: 1\n", ["YAML syntax error"]),
    ("tab-indent", "name: x\nbench:\n\tmass_kg: 3\n", ["YAML syntax error", ":3:"]),
    ("top-level-list", "- a\n- b\n", ["top level is a list"]),
    ("top-level-scalar", "hello\n", ["top level is a text, not a mapping"]),
    ("binary-garbage", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe", ["binary file"]),
    ("latin1", "name: caf\xe9\n".encode("latin-1"), ["not UTF-8"]),
    ("directory", "<dir>", ["is a directory"]),
    ("missing-file", "<missing>", ["no such file"]),
    ("missing-sections", "name: t\n", ["missing section", "bench", ":1:1"]),
    ("missing-name", "bench: {}\nreferences: {}\ncampaign: {}\n", ["'name' is missing"]),
    ("unknown-top-key", BASE + "benchh: {}\n", ["unknown key 'benchh'", "Did you mean 'bench'"]),
    (
        "misspelt-nested",
        BASE + "bench:\n  valve:\n    c_maxx_m3_s_pa: 1e-8\n",
        ["bench.valve.c_maxx_m3_s_pa", "Did you mean 'c_max_m3_s_pa'", ":5:5"],
    ),
    ("wrong-type", BASE + "bench:\n  mass_kg: heavy\n", ["bench.mass_kg", "'heavy'", ":4:3"]),
    ("section-as-scalar", BASE + "bench: 5\n", ["bench", "dictionary"]),
    (
        "negative-ramp",
        BASE + "references:\n  force:\n    ramp_up_s: -0.5\n",
        ["references.force.ramp_up_s", "greater than 0", "-0.5"],
    ),
    (
        "zero-ramp-down",
        BASE + "references:\n  force: {ramp_down_s: 0}\n",
        ["references.force.ramp_down_s", "greater than 0"],
    ),
    (
        "negative-rest",
        BASE + "references:\n  position: {rest_before_s: -1}\n",
        ["rest_before_s", "greater than or equal to 0"],
    ),
    (
        "zero-sample-period",
        BASE + "control: {sample_period_s: 0}\n",
        ["control.sample_period_s", "greater than 0"],
    ),
    ("zero-cycles", BASE + "campaign: {cycles: 0}\n", ["campaign.cycles", "greater than or equal"]),
    ("fractional-cycles", BASE + "campaign: {cycles: 2.5}\n", ["campaign.cycles", "integer"]),
    (
        "bad-strategy",
        BASE + "references:\n  switch: {strategy: magic}\n",
        ["references.switch.strategy", "desired-position"],
    ),
    (
        "plateau-beyond-supply",
        BASE + "references:\n  force: {plateau_n: 2000}\n",
        ["references.force.plateau_n", "beyond what the supply can push", "754"],
    ),
    (
        "move-beyond-stroke",
        BASE + "references:\n  position: {end_m: 0.3}\n",
        ["references.position.end_m", "beyond the stroke"],
    ),
    (
        "vmax-unreachable",
        BASE + "references:\n  position: {v_max_m_s: 3.0}\n",
        ["references.position.v_max_m_s", "cannot reach", "v_max_m_s <="],
    ),
    (
        "threshold-outside-move",
        BASE + "references:\n  switch: {threshold_m: 0.3}\n",
        ["references.switch.threshold_m", "outside the move"],
    ),
    (
        "structure-outside-stroke",
        BASE + "bench:\n  structure: {position_m: 0.3}\n",
        ["bench.structure.position_m", "outside the stroke"],
    ),
    (
        "sample-period-too-long",
        BASE + "control: {sample_period_s: 0.05, substeps: 1}\n",
        ["control.sample_period_s", "RK4 step", "substeps >="],
    ),
    ("rod-thicker-than-bore", BASE + "bench: {rod_m: 0.05}\n", ["rod_m", "smaller than bore_m"]),
    (
        "static-below-coulomb",
        BASE + "bench:\n  friction: {static_n: 10}\n",
        ["bench.friction", "at least coulomb_n"],
    ),
    (
        "trace-beyond-cycles",
        BASE + "campaign: {cycles: 5, trace_cycles: [9]}\n",
        ["campaign.trace_cycles.0", "beyond the campaign"],
    ),
    ("extends-missing", "extends: nowhere.yaml\nname: t\n", ["extends", "does not exist", ":1:1"]),
    ("extends-not-text", "extends: 5\nname: t\n", ["'extends' must name a bundled profile"]),
    ("extends-loop", "<loop>", ["loop"]),
    ("extends-broken-parent", "<broken-parent>", ["parent.yaml", "mass_kg", "profile it extends"]),
    (
        "unknown-statistic",
        BASE + "acceptance:\n  pos_mea_mm: {max: 1}\n",
        ["acceptance.pos_mea_mm", "Did you mean 'pos_mae_mm'"],
    ),
    (
        "limit-min-above-max",
        BASE + "acceptance:\n  pos_mae_mm: {min: 2, max: 1}\n",
        ["acceptance.pos_mae_mm", "larger than max"],
    ),
    ("limit-empty", BASE + "acceptance:\n  load_mae_n: {}\n", ["needs min, max or both"]),
    (
        "duplicate-key",
        BASE + "campaign: {cycles: 3}\ncampaign: {cycles: 4}\n",
        ["duplicate key", "first given at line 3"],
    ),
    ("key-not-text", BASE + "1: 2\n", ["keys must be text"]),
]


@pytest.mark.parametrize(("case", "content", "expected"), BROKEN, ids=[b[0] for b in BROKEN])
def test_broken_profile_exits_2_with_actionable_message(case, content, expected, tmp_path, capsys):
    target = tmp_path / f"{case}.yaml"
    if content == "<dir>":
        target.mkdir()
    elif content == "<missing>":
        pass
    elif content == "<loop>":
        (tmp_path / "other.yaml").write_text(f"extends: {case}.yaml\nname: o\n")
        target.write_text("extends: other.yaml\nname: t\n")
    elif content == "<broken-parent>":
        (tmp_path / "parent.yaml").write_text(BASE + "bench: {mass_kg: -3}\n")
        target.write_text("extends: parent.yaml\nname: t\n")
    elif isinstance(content, bytes):
        target.write_bytes(content)
    else:
        target.write_text(content)
    code, out = run_cli(["validate", str(target)], capsys)
    assert code == 2, out
    assert "Traceback" not in out
    assert "error:" in out
    for piece in expected:
        assert piece in out, f"{piece!r} not in message:\n{out}"


def test_unknown_option_is_usage_error(capsys):
    code, out = run_cli(["show", "--bogus"], capsys)
    assert code == 2
    assert "Traceback" not in out


def test_root_profile_with_empty_sections_takes_defaults(tmp_path):
    f = tmp_path / "root.yaml"
    f.write_text(ROOT_MIN)
    p = load_profile(f)
    assert p.bench.mass_kg == 17.0 and p.campaign.cycles == 1000


@pytest.mark.parametrize("name", ["[/]", "[bold]x", "x:smile:y", "a:x:0:b"])
def test_names_with_markup_or_emoji_codes_print_as_written(name, tmp_path, capsys):
    code, text = run_cli(["run", str(tmp_path / name)], capsys)
    assert code == 2 and f"{tmp_path / name}: no such file" in text and "Traceback" not in text
