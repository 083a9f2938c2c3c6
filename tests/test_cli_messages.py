"""What the command line says to a user who got something wrong, and the small things a
CLI user expects (--version, --set on validate and show, flags shown as flags, JUnit)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import xmlschema

from fatigue_bench.outputs.junit import junit_xml

from .support.cli import cli

DATA = Path(__file__).parent / "data"


def problem_line(r) -> str:
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr and r.stderr.startswith("error: 1 problem")
    return r.stderr.splitlines()[1]


@pytest.mark.parametrize(
    ("text", "says", "never"),
    [
        ("bench: {stroke_m: 500}\n", ["in metres", "<= 5", "default 0.5"], ["Bench("]),
        ("references:\n  force:\n  plateau_n: 100\n",
         ["is a key of references.force", "indented under 'force:'"], []),
        ("acceptance: {pos_mae_mm: {maximum: 1}}\n",
         ["Did you mean 'max'?", "Valid keys here: min, max, within_pct, max_pct, action."],
         ["here: ."]),
    ],
    ids=["unit", "indentation", "acceptance-key"],
)  # fmt: skip
def test_a_wrong_profile_says_what_is_valid_in_a_few_words(tmp_path, text, says, never):
    prof = tmp_path / "p.yaml"
    prof.write_text("extends: smoke\n" + text)
    line = problem_line(cli("validate", str(prof)))
    assert str(prof) in line and len(line) < 400, line
    for s in says:
        assert s in line, line
    for s in never:
        assert s not in line, line


def test_a_section_level_error_does_not_print_the_section(tmp_path):
    line = problem_line(cli("validate", "smoke", "--set", "bench.supply_pressure_pa=7"))
    assert "must exceed atmospheric_pressure_pa" in line and "Bench(" not in line
    assert len(line) < 200, line


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["validate", "smoke", "--sett", "x"], "No such option: --sett"),
        (["run", "smoke", "--cycles", "abc"], "Invalid value for '--cycles'"),
        (["nosuch"], "No such command 'nosuch'"),
    ],
)
def test_command_line_mistakes_print_in_the_same_style_as_profile_mistakes(args, says):
    line = problem_line(cli(*args))
    assert says in line and "--help" in line and "╭" not in line


def test_version_validate_show_with_set_and_flags_in_help():
    r = cli("--version")
    assert r.returncode == 0 and r.stdout.startswith("fatigue-bench ")
    r = cli("validate", "smoke", "--set", "campaign.cycles=7")
    assert r.returncode == 0 and "7 cycles" in r.stdout
    r = cli("show", "smoke", "--set", "campaign.cycles=7")
    assert r.returncode == 0 and "  cycles: 7\n" in r.stdout
    r = cli("run", "--help")
    quiet = next(line for line in r.stdout.splitlines() if "--quiet" in line)
    assert "<bool>" not in quiet and "<bool>" not in r.stdout
    r = cli("emulate", "--help", env={"COLUMNS": "200"})  # a paragraph wraps at the terminal
    assert "The shared key, if any, comes from the file named by" in r.stdout


SUMMARY = {
    "profile": "p",
    "status": "failed-acceptance",
    "completed_cycles": 30,
    "planned_cycles": 30,
    "acceptance": {
        "limits": {
            "pos_mae_mm": {"min": None, "max": 1.6, "failing_cycles": 25, "judged_cycles": 30,
                           "first_failing": list(range(3, 28)), "worst_value": 2.5},
            "static_err_fwd_mm": {"min": -0.6, "max": 0.6, "failing_cycles": 0,
                                  "judged_cycles": 30, "first_failing": [], "worst_value": 0.1},
            "late_commands": {"min": None, "max": 5, "failing_cycles": 0, "judged_cycles": 0,
                              "first_failing": [], "worst_value": None},
        }
    },
}  # fmt: skip


def _valid_junit(tree_or_path):
    """Validate against tests/data/junit.xsd (the format CI reporters read), and check that
    the suite's counts are those of its test cases."""
    tree = ET.parse(tree_or_path) if isinstance(tree_or_path, Path) else tree_or_path
    xmlschema.XMLSchema(DATA / "junit.xsd").validate(tree)
    suite = tree.getroot().find("testsuite")
    cases = list(suite.iter("testcase"))
    for what, tag in (("failures", "failure"), ("errors", "error"), ("skipped", "skipped")):
        assert int(suite.get(what)) == sum(c.find(tag) is not None for c in cases), what
    assert int(suite.get("tests")) == len(cases)
    return tree


def test_junit_has_one_case_per_limit_failed_with_its_cycles(tmp_path):
    root = _valid_junit(junit_xml(SUMMARY, tmp_path, "", "2026-12-18T06:43:25Z",
                                  "2026-12-18T06:43:36Z")).getroot()  # fmt: skip
    assert root.find("testsuite").get("time") == "11.000"
    suite = root.find("testsuite")
    assert (suite.get("tests"), suite.get("failures"), suite.get("skipped")) == ("4", "1", "1")
    cases = {c.get("name"): c for c in suite.iter("testcase")}
    failure = cases["pos_mae_mm <= 1.6"].find("failure")
    assert "25 of 30 cycles" in failure.get("message") and "cycles 3, 4," in failure.get("message")
    assert "and 5 more" in failure.get("message") and "worst 2.5" in failure.get("message")
    assert cases["static_err_fwd_mm within [-0.6, 0.6]"].find("failure") is None
    assert cases["late_commands <= 5"].find("skipped") is not None
    aborted = _valid_junit(junit_xml({**SUMMARY, "status": "aborted"}, tmp_path,
                                     "SafetyStop: x\nmore")).getroot()  # fmt: skip
    error = aborted.find("testsuite/testcase/error")
    assert error.get("message") == "aborted: SafetyStop: x" and "more" in error.text


def test_run_writes_junit_that_a_reporter_reads(tmp_path):
    out, xml = tmp_path / "run", tmp_path / "reports" / "junit.xml"
    r = cli("run", "smoke", "--cycles", "2", "--out", str(out), "--no-report", "--quiet",
            "--junit", str(xml))  # fmt: skip
    assert r.returncode == 0, r.stderr
    suite = _valid_junit(xml).getroot().find("testsuite")
    assert suite.get("timestamp") and float(suite.get("time")) >= 0
    assert suite.get("failures") == "0" and suite.get("errors") == "0"
    assert int(suite.get("tests")) == len(list(suite.iter("testcase"))) >= 7


def test_a_duration_typed_in_the_wrong_unit_is_pointed_out(tmp_path):
    prof = tmp_path / "p.yaml"
    prof.write_text("extends: smoke\nreferences:\n  position: {rest_before_s: 700}\n")
    r = cli("validate", str(prof))
    assert r.returncode == 0
    assert "rest_before_s = 700 s: durations are in seconds" in r.stdout
    assert "did you mean 0.7 s?" in r.stdout
    assert "note" not in cli("validate", "smoke").stdout  # the bundled profiles are plausible


def test_simulate_refuses_to_overwrite_and_says_when_the_input_is_long(tmp_path):
    csv, out = tmp_path / "u.csv", tmp_path / "out.csv"
    csv.write_text("t_s,u_v\n0,0\n50,1\n61,0\n")  # 61 "s": milliseconds, probably
    r = cli("simulate", "smoke", "--input", str(csv), "--out", str(out))
    assert r.returncode == 0 and "column t_s is in seconds" in r.stdout
    again = cli("simulate", "smoke", "--input", str(csv), "--out", str(out))
    assert again.returncode == 2 and "--force" in problem_line(again)
    short = tmp_path / "short.csv"
    short.write_text("t_s,u_v\n0,0\n0.5,1\n")
    forced = cli("simulate", "smoke", "--input", str(short), "--out", str(out), "--force")
    assert forced.returncode == 0 and "column t_s" not in forced.stdout
    assert len(out.read_text().splitlines()) < 1000  # overwritten


def test_an_inherited_threshold_that_no_longer_fits_says_so_and_what_design_picks(tmp_path):
    prof = tmp_path / "p.yaml"
    prof.write_text("extends: smoke\nreferences:\n  position: {end_m: 0.15}\n")
    line = problem_line(cli("validate", str(prof)))
    assert "inherited by" in line and "threshold_m = 0.1499" in line


def test_a_ctrl_c_no_command_caught_is_said(tmp_path, monkeypatch, capsys):
    """A Ctrl-C while a run starts (designing, compiling) ends with a line, not silence."""
    import fatigue_bench.cli.run_flow as run_flow
    from fatigue_bench.cli.app import EXIT_SIGINT, main

    def interrupted(*_args):
        raise KeyboardInterrupt

    monkeypatch.setattr(run_flow, "open_session", interrupted)
    with pytest.raises(SystemExit) as exit_:
        main(["run", "smoke", "--out", str(tmp_path / "run"), "--quiet"])
    assert exit_.value.code == EXIT_SIGINT
    assert "interrupted (Ctrl-C)" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_slips_of_a_profile_read_well(tmp_path):
    """issue 32, item 10: a missing name says it is required (not pydantic's placeholder);
    a mistyped 'extends' is offered the bundled profile it resembles."""
    noname = tmp_path / "noname.yaml"
    noname.write_text("bench: {}\nreferences: {}\ncampaign: {}\n")
    r = cli("validate", str(noname))
    assert r.returncode == 2 and "required" in r.stderr and "PydanticUndefined" not in r.stderr
    typo = tmp_path / "typo.yaml"
    typo.write_text("extends: smok\nname: typo\n")
    r = cli("validate", str(typo))
    assert r.returncode == 2 and "Did you mean 'smoke'?" in r.stderr, r.stderr
    for command in ("validate", "show"):
        help_text = " ".join(cli(command, "--help").stdout.split())
        assert "for this run" not in help_text


def test_an_extending_profile_without_a_name_takes_its_files(tmp_path):
    """issue 32, item 10: it no longer inherits its parent's name (a run folder named
    'specimen-...' for another test)."""
    from fatigue_bench.campaign.inputs import load_checked

    mine = tmp_path / "plateau-200.yaml"
    mine.write_text("extends: specimen\nreferences:\n  force: {plateau_n: 200}\n")
    assert load_checked(str(mine)).name == "plateau-200"


def test_a_slow_first_run_says_it_compiles_even_to_a_log(monkeypatch, capsys):
    """issue 32, item 9: written to a pipe or a log, the 'compiling' line comes at once,
    not only when the run has ended."""
    from types import SimpleNamespace

    from fatigue_bench.campaign.inputs import load_checked
    from fatigue_bench.cli import run_display

    said_before_the_run = []

    def run(should_stop, on_cycle=None):
        said_before_the_run.append(capsys.readouterr().err)
        return SimpleNamespace(completed=1)

    monkeypatch.setattr(run_display, "is_warm", lambda: False)
    runner = SimpleNamespace(profile=load_checked("smoke"), planned=1,
                             bench=SimpleNamespace(kind="simulated"))  # fmt: skip
    session = SimpleNamespace(runner=runner, done_before=0, run=run)
    run_display.run_with_display(session, quiet=False, should_stop=lambda: False)
    assert "compiling the simulation" in said_before_the_run[0]


def test_limits_in_shares_of_the_plateau_follow_the_profile(tmp_path):
    """issue 32, item 2: specimen's load limits are said relative to its plateau, so a
    profile that extends it with another plateau (or a --set of it) keeps their shares;
    an absolute bound stated below wins; a share on a statistic not of the load is refused
    at its line; validate notes a band that the profile's own plateau breaks and a safety
    window beyond the stroke."""
    from fatigue_bench.campaign.inputs import apply_checked, load_checked
    from fatigue_bench.profile.errors import InputError

    mine = tmp_path / "p200.yaml"
    mine.write_text("extends: specimen\nreferences:\n  force: {plateau_n: 200}\n")
    acc = load_checked(str(mine)).acceptance
    assert (acc["force_peak_n"].min, acc["force_peak_n"].max) == (196.0, 204.0)
    assert acc["load_mae_n"].max == 2.0 and acc["contact_peak_n"].max == 10.0
    acc = apply_checked(load_checked("specimen"), {"references.force.plateau_n": 300.0},
                        "--set").acceptance  # fmt: skip
    assert (acc["force_peak_n"].min, acc["force_peak_n"].max) == (294.0, 306.0)
    assert load_checked("sn-specimen").acceptance["load_mae_n"].max == 3.5  # its own, absolute
    bad = tmp_path / "bad.yaml"
    bad.write_text("extends: specimen\nacceptance:\n  pos_mae_mm: {within_pct: 2}\n")
    try:
        load_checked(str(bad))
        raise AssertionError("a share of the plateau on pos_mae_mm was taken")
    except InputError as exc:
        text = exc.problems[0].format()
        assert f"{bad}:3:" in text and "within_pct is % of the plateau" in text
    band = tmp_path / "band.yaml"
    band.write_text("extends: p200.yaml\nacceptance:\n  force_peak_n: {min: 245, max: 255}\n")
    r = cli("validate", str(band))
    assert r.returncode == 0 and "does not hold the profile's own plateau (200 N)" in r.stdout
    short = tmp_path / "short.yaml"
    short.write_text("extends: brun2000\nbench: {stroke_m: 0.4, structure: {position_m: 0.18}}\n"
                     "references:\n  position: {start_m: -0.15, end_m: 0.15}\n"
                     "  switch: {threshold_m: 0.1}\n")  # fmt: skip
    r = cli("validate", str(short))
    assert r.returncode == 0 and "beyond the stroke's ends" in r.stdout, r.stdout


def test_every_help_reads_whole_at_80_columns_in_a_users_words():
    """Issue 32, item 10: no option cut short ('--freeze-position-afte…'), no Python type
    ('<list[str]>') beside a value."""
    import typer.testing

    from fatigue_bench.cli.app import _register, app

    _register()
    runner = typer.testing.CliRunner()
    names = [c.name or c.callback.__name__.replace("_", "-") for c in app.registered_commands]
    assert len(names) >= 12
    for name in names:
        r = runner.invoke(app, [name, "--help"], env={"COLUMNS": "80", "TERM": "dumb"})
        assert r.exit_code == 0, (name, r.output)
        assert "…" not in r.output and "list[" not in r.output, (name, r.output)
        assert "<bool>" not in r.output, (name, r.output)
