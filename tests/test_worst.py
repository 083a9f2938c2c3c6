"""The worst value of a judged statistic is the one furthest beyond its limit, in the
summary, the verdict, the console and JUnit alike (issue 32, item 7)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from fatigue_bench.campaign.acceptance import verdict
from fatigue_bench.outputs.junit import junit_xml
from fatigue_bench.profile.schema import Limit
from fatigue_bench.store.summary import column_aggregates

PEAKS = np.array([201.717, 199.16, 200.5, 202.0])  # a 200 N plateau under specimen's band
BAND = Limit(min=245.0, max=255.0)


def test_the_worst_of_a_lower_bound_breach_is_the_furthest_below():
    agg = column_aggregates("force_peak_n", PEAKS, np.arange(1, 5), (BAND.min, BAND.max))
    assert agg["worst"] == 199.16 and agg["cycle_of_worst"] == 2
    table = pd.DataFrame({"cycle": np.arange(1, 5), "force_peak_n": PEAKS})
    v = verdict(table, {"force_peak_n": BAND})
    assert v["limits"]["force_peak_n"]["worst_value"] == 199.16


def test_one_sided_limits_keep_their_worst():
    cycles = np.arange(1, 5)
    assert column_aggregates("force_peak_n", PEAKS, cycles, (None, 201.0))["worst"] == 202.0
    assert column_aggregates("force_peak_n", PEAKS, cycles, (200.0, None))["worst"] == 199.16
    assert column_aggregates("force_peak_n", PEAKS, cycles)["worst"] == 202.0  # not judged
    inside = column_aggregates("force_peak_n", np.array([246.0, 254.5, 250.0]), cycles[:3],
                               (BAND.min, BAND.max))  # fmt: skip
    assert inside["worst"] == 254.5  # none breaks it: the nearest to breaking


def test_junit_names_the_furthest_breach_and_reads_well(tmp_path):
    table = pd.DataFrame({"cycle": np.arange(1, 5), "force_peak_n": PEAKS})
    acc = verdict(table, {"force_peak_n": BAND})
    summary = {"profile": "p", "status": "failed_acceptance", "acceptance": acc,
               "completed_cycles": 4, "planned_cycles": 4}  # fmt: skip
    root = junit_xml(summary, tmp_path).getroot()
    case = next(c for c in root.iter("testcase") if c.get("name").startswith("force_peak_n"))
    assert case.get("name") == "force_peak_n within [245, 255]"
    msg = case.find("failure").get("message")
    assert "worst 199.16" in msg and "beyond [245, 255]" in msg and "outside within" not in msg


def test_the_reports_tables_name_the_statistic_that_failed(tmp_path):
    """A profile extending specimen with a 200 N plateau fails every cycle on force_peak_n,
    which is not a headline statistic: summary.md, the HTML report and the comparison show
    it, with its failing count (issue 32, item 1)."""
    from fatigue_bench.campaign.inputs import apply_checked, load_checked
    from fatigue_bench.campaign.session import new_run
    from fatigue_bench.outputs.comparison import build_comparison
    from fatigue_bench.outputs.report import load_run, summary_markdown, summary_rows
    from fatigue_bench.sim.simulated import SimulatedBench

    # a 200 N plateau judged against the 250 N band in absolute terms (they win over the
    # share of the plateau specimen says its band in)
    settings = {
        "campaign.cycles": 2,
        "references.force.plateau_n": 200.0,
        "acceptance.force_peak_n.min": 245.0,
        "acceptance.force_peak_n.max": 255.0,
    }
    prof = apply_checked(load_checked("specimen"), settings, "--set")
    path = tmp_path / "run"
    out = new_run(prof, SimulatedBench, out=path).run(lambda: False, lambda p: None)
    assert out.completed == 2
    run = load_run(path)
    row = next(r for r in summary_rows(run) if r["statistic"] == "force_peak_n")
    assert row["failing"] == 2 and row["max"] < 245.0
    md = summary_markdown(run)
    assert "force_peak_n" in md
    paths = build_comparison([path, path], tmp_path / "cmp")
    assert any(
        "force_peak_n" in p.read_text() for p in paths.values() if p.suffix in (".md", ".html")
    )
