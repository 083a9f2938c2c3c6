"""A test that stays in contact: one landing, load cycles that run on through every
campaign cycle (a segment each), one release; each window measured on the load cycles it
holds, the statistics it cannot have NaN and not judged; refusals; a resume."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fatigue_bench.campaign.inputs import apply_checked, load_checked
from fatigue_bench.campaign.loop import CycleLoop
from fatigue_bench.campaign.session import new_run, resume_run
from fatigue_bench.control.record import K
from fatigue_bench.profile.errors import InputError
from fatigue_bench.sim.simulated import SimulatedBench

from .test_profiles import run_cli

SHORT = {"campaign.cycles": 4, "references.force.waveform.cycles": 6}


def _profile(**changes):
    return apply_checked(load_checked("in-contact"), {**SHORT, **changes}, "--set")


def test_the_load_cycles_run_on_through_every_segment_without_a_release():
    prof = _profile()
    loop = CycleLoop(prof, SimulatedBench(prof))
    clocks, loads, parts = [], [], []
    for n in range(1, 5):
        stats = loop.run_cycle(n)
        parts.append(stats["in_contact_part"])
        clocks.append(loop.record[:, K.load_k].copy())
        loads.append(loop.record[:, K.contact_force_n].copy())
        if n == 1:
            assert np.isfinite(stats["contact_peak_n"]) and np.isnan(stats["static_err_bwd_mm"])
        else:
            assert np.isnan(stats["contact_peak_n"]) and np.isnan(stats["impact_speed_mm_s"])
        if n in (2, 3):
            assert np.isnan(stats["pos_mae_mm"]) and np.isnan(stats["static_err_fwd_mm"])
            assert np.isnan(stats["t_switch_force_s"]) and np.isnan(stats["t_switch_position_s"])
        assert stats["peak_err_pct"] < 1.5 and stats["valley_err_pct"] < 1.5
    assert parts == [1.0, 2.0, 2.0, 3.0]
    # one clock from the landing to the release: each window goes on where the last ended
    for before, after in zip(clocks, clocks[1:3], strict=False):
        assert after[0] == before[-1] + 1.0
    assert clocks[3][-1] == -1.0  # released
    # the carriage stays on the specimen between the landing and the release
    assert loads[1].min() > 10.0 and loads[2].min() > 10.0 and loads[3][-1] == 0.0


def test_a_test_in_contact_passes_on_what_its_windows_measure_and_resumes_bit_for_bit(tmp_path):
    whole = new_run(_profile(), SimulatedBench, out=tmp_path / "whole").run()
    assert whole.status == "completed", whole.reason
    assert whole.verdict["passed"]
    limits = whole.verdict["limits"]
    # judged where the window has them: the landing's in the first, the backward move's
    # static error in the last only
    assert limits["contact_peak_n"]["judged_cycles"] == 1
    assert limits["static_err_bwd_mm"]["judged_cycles"] == 1
    assert limits["peak_err_pct"]["judged_cycles"] == 4
    cut = new_run(_profile(), SimulatedBench, out=tmp_path / "cut")
    seen = {"n": 0}
    out = cut.run(lambda: seen["n"] >= 2, lambda p: seen.update(n=p.done))
    assert out.status == "interrupted" and out.completed == 2
    load = lambda p: load_checked(str(p))  # noqa: E731
    with pytest.raises(InputError, match="releases at its planned cycle"):
        resume_run(tmp_path / "cut", load, lambda _: SimulatedBench, cycles=6)
    again = resume_run(tmp_path / "cut", load, lambda _: SimulatedBench).run()
    assert again.status == "completed"
    a = pd.read_parquet(tmp_path / "whole" / "cycles.parquet")
    b = pd.read_parquet(tmp_path / "cut" / "cycles.parquet")
    cols = [c for c in a.columns if a[c].dtype.kind == "f" and not c.startswith("t_")]
    pd.testing.assert_frame_equal(a[cols], b[cols])
    import json

    record = json.loads((tmp_path / "whole" / "summary.json").read_text())["test_record"]
    assert record["load_cycles"] == 24 and "in one contact" in record["waveform"]


@pytest.mark.parametrize(
    "settings, said",
    [
        (["references.switch.strategy=desired-position"], "starts at the sensed contact"),
        (["campaign.cycles=1"], "at least 2"),
        (["control.learning.enabled=true"], "repeats no cycle to learn from"),
    ],
)
def test_a_test_in_contact_that_cannot_run_is_refused(capsys, settings, said):
    args = ["validate", "in-contact"] + [a for s in settings for a in ("--set", s)]
    code, out = run_cli(args, capsys)
    assert code == 2 and said in out and "campaign.in_contact" in out, out


def test_a_test_in_contact_needs_load_cycles_and_the_simulated_bench(tmp_path, capsys):
    prof = tmp_path / "p.yaml"
    prof.write_text("extends: specimen\nname: p\ncampaign: {in_contact: true, cycles: 3}\n")
    code, out = run_cli(["validate", str(prof)], capsys)
    assert code == 2 and "needs load cycles" in out, out

    class Remote:
        kind = "udp"
        closed = False

        def __init__(self, profile):
            pass

        def close(self):
            Remote.closed = True

    with pytest.raises(InputError, match="simulated bench only"):
        new_run(_profile(), Remote, out=tmp_path / "remote")
    assert Remote.closed and not (tmp_path / "remote").exists()


def test_a_specimen_ages_while_it_stays_in_contact_and_its_failure_ends_the_test(tmp_path):
    """The damage law counts the load cycles within the contact as they close: the
    specimen ages window after window without a release, each window measures the
    stiffness it has (from its load cycles), and the failure criterion ends the test in
    contact."""
    law = {"bench.structure.damage.enabled": True,
           "bench.structure.damage.reference_force_n": 250.0,
           "bench.structure.damage.reference_cycles": 1500.0,
           "bench.structure.damage.exponent": 3.0}  # fmt: skip
    prof = _profile(**{"campaign.cycles": 40, "references.force.waveform.cycles": 20, **law})
    out = new_run(prof, SimulatedBench, out=tmp_path / "run").run()
    rows = pd.read_parquet(tmp_path / "run" / "cycles.parquet")
    assert out.status == "completed", out.reason
    assert "specimen failed: stiffness down to" in out.reason
    assert 10 < len(rows) < 40  # failed in contact, before the planned release
    assert (rows.in_contact_part.iloc[1:] == 2.0).all()
    assert (np.diff(rows.damage) > 0).all() and rows.damage.iloc[0] > 0.0
    # each window measures the stiffness its specimen had (the plant's, set at the
    # window's start from the damage before it): within 2 %
    true_k = 200.0 * (1.0 - np.r_[0.0, rows.damage.to_numpy()[:-1]])
    np.testing.assert_allclose(rows.stiffness_n_mm[:-1], true_k[:-1], rtol=0.02)
