"""What the inspection of a specimen found, stated after its run and drawn into the test
record; refusals of what cannot be stated."""

from __future__ import annotations

import json

from fatigue_bench.campaign.inputs import apply_checked, load_checked
from fatigue_bench.campaign.session import new_run
from fatigue_bench.sim.simulated import SimulatedBench

from .test_profiles import run_cli


def test_an_inspection_goes_into_the_test_record_and_a_field_stated_again_replaces_it(
        tmp_path, capsys):  # fmt: skip
    prof = apply_checked(load_checked("specimen"), {"campaign.cycles": 2}, "--set")
    out = new_run(prof, SimulatedBench, out=tmp_path / "run").run()
    run = str(out.folder)
    code, said = run_cli(["inspect", run, "--failure-location", "the fillet, 2 mm from the "
                          "upper grip", "--by", "A. Tester"], capsys)  # fmt: skip
    assert code == 0 and "failure_location = the fillet" in said, said
    code, _ = run_cli(["inspect", run, "--failure-mode", "fatigue crack, beach marks",
                       "--by", "B. Tester"], capsys)  # fmt: skip
    assert code == 0
    kept = json.loads((out.folder / "inspection.json").read_text())
    assert kept["failure_location"].startswith("the fillet") and kept["inspected_by"] == "B. Tester"
    # the run's own summary is left as the run wrote it; the report draws both
    assert "failure_location" not in json.loads((out.folder / "summary.json").read_text())[
        "test_record"]
    code, _ = run_cli(["report", run], capsys)
    text = (out.folder / "summary.md").read_text()
    assert code == 0 and "| Failure location (as inspected) | the fillet, 2 mm" in text
    assert "| Failure mode (as inspected) | fatigue crack, beach marks |" in text
    assert "| Inspected by | B. Tester |" in text


def test_an_inspection_that_cannot_be_stated_is_refused(tmp_path, capsys):
    code, said = run_cli(["inspect", str(tmp_path), "--by", "x"], capsys)
    assert code == 2 and "is not a run folder" in said
    prof = apply_checked(load_checked("smoke"), {"campaign.cycles": 1}, "--set")
    out = new_run(prof, SimulatedBench, out=tmp_path / "run").run()
    code, said = run_cli(["inspect", str(out.folder)], capsys)
    assert code == 2 and "state at least one of --failure-location" in said
    code, said = run_cli(["inspect", str(out.folder), "--note", "two\nlines"], capsys)
    assert code == 2 and "--note" in said and "one line" in said
    assert not (out.folder / "inspection.json").exists()
