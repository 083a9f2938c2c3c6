"""Reports and plots: self-contained HTML, every figure present, partial runs said, comparisons."""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd
import pytest

from fatigue_bench.campaign.inputs import apply_checked, load_checked
from fatigue_bench.campaign.session import new_run
from fatigue_bench.outputs.report import build_comparison, build_report, load_run
from fatigue_bench.sim.simulated import SimulatedBench

from .test_profiles import run_cli


def make_run(
    path: Path,
    cycles: int = 3,
    seed: int | None = None,
    stop_after: int | None = None,
    threshold: float | None = None,
) -> Path:
    changes = {"campaign.cycles": cycles}
    if seed is not None:
        changes["campaign.seed"] = seed
    if threshold is not None:
        changes["references.switch.threshold_m"] = threshold
    prof = apply_checked(load_checked("smoke"), changes, "--set")
    done = {"n": 0}

    def stop():
        return stop_after is not None and done["n"] >= stop_after

    def on_cycle(p):
        done["n"] = p.done

    new_run(prof, SimulatedBench, out=path).run(stop, on_cycle)
    return path


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    return make_run(tmp_path_factory.mktemp("rep") / "run", cycles=4)


@pytest.mark.slow
def test_report_is_self_contained_and_names_only_existing_figures(run_dir):
    paths = build_report(run_dir)
    for p in paths.values():
        assert p.is_file() and p.stat().st_size > 0
    page = paths["report"].read_text()
    # no network references: every image is embedded, no external CSS, fonts or scripts
    assert not re.search(r"(src|href)\s*=\s*['\"]?(https?:)?//", page)
    assert "<script" not in page
    imgs = re.findall(r"<img src=\"([^\"]+)\"", page)
    assert imgs and all(src.startswith("data:image/png;base64,") for src in imgs)
    # one embedded image per figure file the report says it drew
    figures = [k for k in paths if k not in ("report", "summary")]
    assert len(imgs) == len(figures)
    # the verdict comes first, then the summary against limits and paper
    assert page.index("class='verdict") < page.index("Summary against the acceptance")
    # the paper's figures of the worst cycle; the first and the last beside it, compared
    worst = load_run(run_dir).summary.worst.cycle
    assert f"Cycle {worst} (" in page and "the paper's figures" in page
    assert {f"cycle-{worst}-{k}" for k in ("tracking", "errors", "control")} <= set(paths)
    assert "cycles-compared" in paths and "The report's cycles compared" in page
    for named in ("1 (first", "4 (last"):
        assert named in page
    assert "Resolved profile" in page and "Provenance" in page
    md = paths["summary"].read_text()
    assert md.startswith("## fatigue-bench: smoke") and "| pos_mae_mm (mm) |" in md


@pytest.mark.slow
def test_partial_run_report_says_so(tmp_path):
    run = make_run(tmp_path / "run", cycles=6, stop_after=2)
    page = build_report(run)["report"].read_text()
    assert "Interrupted: a partial run" in page
    assert "2 of 6 cycles completed" in page and "--resume" in page
    assert "Partial run" in (run / "summary.md").read_text()


@pytest.mark.slow
def test_a_report_drawn_while_a_run_writes_the_folder_says_so_and_does_not_outlive_it(
    tmp_path, capsys
):
    """The issue's probe: `report D` while `run --resume D --no-report` goes on. The report
    says it was drawn in progress; the resumed run, which draws none of its own, removes
    it at its end instead of leaving "11 of 400 cycles" beside a complete table."""
    from fatigue_bench.store.files import FolderLock

    run = make_run(tmp_path / "run", cycles=6, stop_after=2)
    lock = FolderLock(run)
    lock.acquire("fatigue-bench run --resume (a test)", "now")
    try:
        md = build_report(run)["summary"].read_text()
    finally:
        lock.release()
    assert "In progress: drawn while process" in md and "a test" in md
    assert "Interrupted" not in md
    code, out = run_cli(["run", "--resume", str(run), "--no-report"], capsys)
    assert code == 0, out
    assert not (run / "report.html").exists() and not (run / "summary.md").exists()
    assert "removed report.html and summary.md" in out and "fatigue-bench report" in out
    page = build_report(run)["report"].read_text()
    assert "6 of 6 cycles completed" in page and "In progress" not in page


@pytest.mark.slow
def test_comparison_over_three_runs(tmp_path, run_dir, capsys):
    other = make_run(tmp_path / "seed7", cycles=3, seed=7)
    third = make_run(tmp_path / "thr", cycles=3, threshold=0.2268)
    out = tmp_path / "cmp"
    code, text = run_cli(
        ["report", str(run_dir), str(other), str(third), "--out", str(out)], capsys
    )
    assert code == 0 and "comparison.html" in text
    page = (out / "comparison.html").read_text()
    for name in (run_dir.name, "seed7", "thr"):
        assert name in page
    assert (out / "figures" / "comparison-trends.png").is_file()
    assert "data:image/png;base64," in page
    md = (out / "comparison.md").read_text()
    assert "pos_mae_mm" in md and "mean / max" in md
    # each run labelled by what differs, and a table of it
    assert "What differs" in page and "campaign.seed" in page and "cycles=3, seed=7" in page
    assert "- campaign.cycles: 4 / 3 / 3" in md and "- campaign.seed: 2000 / 7 / 2000" in md


def test_plot_command(run_dir, tmp_path, capsys):
    out = tmp_path / "c1.png"
    code, text = run_cli(["plot", str(run_dir), "--cycle", "1", "--out", str(out)], capsys)
    assert code == 0 and out.stat().st_size > 10_000
    code, text = run_cli(["plot", str(run_dir), "--cycle", "99", "--out", str(out)], capsys)
    assert code == 2 and "no stored trace" in text and "valid: 1, 2" in text


def test_report_of_a_damaged_sweep_folder_says_what_is_wrong(tmp_path, capsys):
    (tmp_path / "sweep.json").write_text("{}")
    code, text = run_cli(["report", str(tmp_path)], capsys)
    assert code == 2 and "is not a sweep specification" in text
    assert str(tmp_path / "sweep.json") in text and "Traceback" not in text


def test_report_of_a_non_run_folder_exits_2(tmp_path, capsys):
    code, text = run_cli(["report", str(tmp_path)], capsys)
    assert code == 2 and "is not a run folder" in text


def test_comparison_via_library(tmp_path, run_dir):
    a = make_run(tmp_path / "a", cycles=2)
    paths = build_comparison([run_dir, a], tmp_path / "out")
    assert paths["report"].is_file()


def test_the_contact_force_is_named_for_what_recorded_it():
    import pandas as pd

    from fatigue_bench.outputs.run_data import RunData
    from fatigue_bench.store.record import Manifest, RunRecord

    def label(manifest):
        record = RunRecord(Path("r"), Manifest.model_validate(manifest), None, "")
        return RunData(record, pd.DataFrame()).contact_label

    assert label({"plant": "simulated"}) == "true contact force"
    assert label({}) == "true contact force"  # runs from before the manifest said
    assert label({"plant": "udp://10.0.0.2:8750"}) == "load cell"
    assert label({"plant": "mylab:rig-3"}) == "contact force (from the plant)"


@pytest.mark.parametrize("where", ["report", "comparison", "plot"])
def test_an_output_folder_that_cannot_be_made_exits_2(where, run_dir, tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    args = {
        "report": ["report", str(run_dir), "--out", str(blocker / "rep")],
        "comparison": ["report", str(run_dir), str(run_dir), "--out", str(blocker / "cmp")],
        "plot": ["plot", str(run_dir), "--cycle", "1", "--out", str(blocker / "x.png")],
    }[where]
    code, text = run_cli(args, capsys)
    assert code == 2 and "cannot be created" in text and "Traceback" not in text, text


def test_the_main_trends_show_what_is_judged_and_the_load_and_never_a_flat_series():
    import numpy as np
    import pandas as pd

    from fatigue_bench.outputs.plots import trend_groups

    n = 20
    table = pd.DataFrame(
        {
            "cycle": np.arange(1, n + 1),
            "pos_mae_mm": np.linspace(0.5, 0.6, n),  # judged
            "u_sat_frac": np.zeros(n),  # judged, flat: still shown (its limit is the point)
            "load_mae_n": np.linspace(2, 3, n),  # the load: shown, judged or not
            "impact_speed_mm_s": np.linspace(8, 9, n),  # varies: the secondary figure
            "damage": np.zeros(n),  # flat: nowhere
            "jitter_p99_us": np.full(n, np.nan),  # not on this bench: nowhere
        }
    )
    limits = {"pos_mae_mm": {"max": 1.6}, "u_sat_frac": {"max": 0.0}}
    main, more = trend_groups(table, limits)
    assert main == ["pos_mae_mm", "load_mae_n", "u_sat_frac"]
    assert more == ["impact_speed_mm_s"]


def test_the_best_sweep_variant_is_a_passing_one_or_none_is_named():
    import pandas as pd

    from fatigue_bench.outputs.sweep_report import _best_line

    key = "references.switch.threshold_m"
    table = pd.DataFrame(
        {
            "id": ["v0001", "v0002", "v0003"],
            key: [0.2265, 0.226549999999, 0.2266],
            "status": ["failed-acceptance", "completed", "completed"],
            "force_max_err_n_max": [15.32, 12.5, 13.0],
        }
    )
    line = _best_line(table, [key], "force_max_err_n_max")
    assert "Best passing variant" in line and "12.5 at" in line and "0.22655 (v0002)" in line
    none = _best_line(table.assign(status="failed-acceptance"), [key], "force_max_err_n_max")
    assert "No variant passes acceptance" in none and "15.32" not in none


def test_a_sweep_figure_draws_the_per_cycle_limit_of_what_it_aggregates(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fatigue_bench.outputs.sweep_report import _limit_line, variant_limits

    (tmp_path / "variants" / "v0001").mkdir(parents=True)
    (tmp_path / "variants" / "v0001" / "profile.yaml").write_text(
        "acceptance:\n  force_max_err_n: {max: 14}\n  static_err_fwd_mm: {min: -0.6, max: 0.6}\n"
    )
    limits = variant_limits(tmp_path)
    assert limits["force_max_err_n"] == {"min": None, "max": 14}
    fig, ax = plt.subplots()
    _limit_line(ax, "force_max_err_n_max", limits)
    _limit_line(ax, "static_err_fwd_mm_mean", limits)
    _limit_line(ax, "switch_du_v_max", limits)  # no limit: no line
    drawn = sorted(line.get_ydata()[0] for line in ax.get_lines())
    plt.close(fig)
    assert drawn == [-0.6, 0.6, 14]


#: where the headless browser may be (the Debian package, Google's, the snap)
BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")

#: measures the laid-out page inside its frame and posts the figures to the frame's parent
MEASURE = """<script>
addEventListener('load', () => {
  const heads = [...document.querySelector('table.summary').querySelectorAll('th')];
  parent.postMessage(JSON.stringify({
    w: innerWidth, page: document.documentElement.scrollWidth,
    right: Object.fromEntries(heads.map(th => [th.textContent.trim(),
                                               Math.round(th.getBoundingClientRect().right)]))
  }), '*');
});
</script>"""

#: headless Chromium's window is at least 500 px wide: the report is laid out in a frame
#: of the width under test, and the parent writes what the frame measured into its DOM
FRAME = """<!doctype html><body style="margin:0">
<pre id="measured"></pre>
<script>addEventListener('message', e => {
  document.getElementById('measured').textContent = e.data; });</script>
<iframe src="report.html" style="width:WIDTHpx;height:900px;border:0"></iframe></body>"""


@pytest.mark.slow
@pytest.mark.parametrize("width", [390, 1280])
def test_the_report_reads_on_a_phone_and_a_desktop_without_sideways_scrolling(
    run_dir, tmp_path, width
):
    """At 390 px (a phone) and 1280 px the page never scrolls sideways, and the summary
    table shows each statistic's limit, worst value and failing cycles on screen."""
    import json
    import shutil
    import subprocess

    browser = next((b for b in map(shutil.which, BROWSERS) if b), None)
    if browser is None:
        pytest.skip("no headless Chromium on this machine")
    page = build_report(run_dir)["report"].read_text()
    (tmp_path / "report.html").write_text(page.replace("</body>", MEASURE + "</body>"))
    probe = tmp_path / "frame.html"
    probe.write_text(FRAME.replace("WIDTH", str(width)))
    r = subprocess.run(
        [browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
         f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1400,1000",
         "--virtual-time-budget=10000", "--dump-dom", probe.as_uri()],
        capture_output=True, text=True, timeout=180,
    )  # fmt: skip
    found = re.search(r'<pre id="measured">(.+?)</pre>', r.stdout)
    assert found, r.stderr[-2000:]
    seen = json.loads(found.group(1).replace("&quot;", '"'))
    assert seen["w"] == width and seen["page"] <= width, seen
    for column in ("statistic", "limit", "worst", "failing"):
        assert 0 < seen["right"][column] <= width, (column, seen)


def _square(path: Path, fail: bool = False) -> Path:
    """A small figure job (module level: a forked worker runs it by reference)."""
    from fatigue_bench.outputs.plots import _plt, _save

    if fail:
        raise ValueError("this figure cannot be drawn")
    plt = _plt()
    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot([0, 1, 2], [0, 1, 0])
    ax.set_title(path.stem)
    return _save(fig, path)


def test_figures_drawn_side_by_side_are_the_ones_drawn_in_turn(tmp_path, monkeypatch):
    from fatigue_bench.outputs import drawing

    def jobs(folder: Path) -> dict:
        return {f"f{i}": (_square, (folder / f"f{i}.png",)) for i in range(4)}

    told: dict[int, list] = {1: [], 2: []}  # the progress heard, figure by figure
    monkeypatch.setattr(drawing, "workers", lambda: 1)
    alone = drawing.draw(jobs(tmp_path / "alone"), lambda *a: told[1].append(a))
    monkeypatch.setattr(drawing, "workers", lambda: 2)
    side = drawing.draw(jobs(tmp_path / "side"), lambda *a: told[2].append(a))
    assert list(side) == list(alone) == ["f0", "f1", "f2", "f3"]
    assert told[1] == told[2] == [(1, 4), (2, 4), (3, 4), (4, 4)]  # issue 32, item 9
    for key in alone:
        assert side[key].parent.name == "side"
        assert side[key].read_bytes() == alone[key].read_bytes()


def test_a_figure_that_fails_in_a_worker_fails_the_draw(tmp_path, monkeypatch):
    from fatigue_bench.outputs import drawing

    monkeypatch.setattr(drawing, "workers", lambda: 2)
    jobs = {f"f{i}": (_square, (tmp_path / f"f{i}.png", i == 2)) for i in range(4)}
    with pytest.raises(ValueError, match="cannot be drawn"):
        drawing.draw(jobs)


def test_report_export_writes_the_cycles_with_a_units_row(run_dir, tmp_path, capsys):
    """Issue 32: exports with units, for a lab's tools."""
    out = tmp_path / "cycles-units.csv"
    code, text = run_cli(["report", str(run_dir), "--export", str(out)], capsys)
    assert code == 0 and f"wrote {out} (4 cycles, a units row)" in text, text
    names, units = out.read_text().splitlines()[:2]
    unit = dict(zip(names.split(","), units.split(","), strict=True))
    assert (unit["cycle"], unit["pos_mae_mm"], unit["force_mae_n"], unit["u_sat_frac"]) == (
        "-", "mm", "N", "-")  # fmt: skip
    back = pd.read_csv(out, skiprows=[1])
    table = pd.read_parquet(run_dir / "cycles.parquet")
    pd.testing.assert_frame_equal(back, table, check_dtype=False, rtol=1e-8)
    code, text = run_cli(["report", str(run_dir), str(run_dir), "--export", str(out)], capsys)
    assert code == 2 and "--export" in text
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    code, text = run_cli(["report", str(run_dir), "--export", str(blocker / "x.csv")], capsys)
    assert code == 2 and "cannot be written" in text and "Traceback" not in text, text


def test_a_comparison_beside_the_papers_benchmark_has_the_papers_column(tmp_path):
    runs = []
    for name in ("brun2000-plus", "brun2000"):
        prof = apply_checked(load_checked(name), {"campaign.cycles": 1}, "--set")
        new_run(prof, SimulatedBench, out=tmp_path / name).run(lambda: False)
        runs.append(tmp_path / name)
    md = build_comparison(runs, tmp_path / "cmp")["summary"].read_text()
    assert "| statistic | brun2000-plus | brun2000 | the paper |" in md
    assert re.search(r"\| pos_max_err_mm \| [^|]+ \| [^|]+ \| 38 \|", md)
    assert "- references.switch.release: force-end / threshold" in md
    # without a run of the paper's benchmark among them: no paper's column
    md = build_comparison([runs[0], runs[0]], tmp_path / "cmp2")["summary"].read_text()
    assert "the paper" not in md
