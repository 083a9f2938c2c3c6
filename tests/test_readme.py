"""The README's quick start and .ci/run stay in step."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def quick_start_lines() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```sh\n(.*?)```", section, re.S).group(1)
    return [line for line in block.splitlines() if line.strip()]


def test_quick_start_has_exactly_two_lines():
    lines = quick_start_lines()
    assert len(lines) == 2
    assert "fatigue-bench" in lines[0]
    assert "pytest" in lines[1] and "[test]" in lines[1]


def test_ci_runs_the_readme_test_line():
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert quick_start_lines()[1] in ci


def test_the_readme_sample_shows_every_row_the_run_prints():
    """Issue 32, item 10: the sample of what `fatigue-bench run` ends with lists the
    statistics the run's table has, in its order."""
    from fatigue_bench.campaign.inputs import load_checked
    from fatigue_bench.spec.statistics import STATISTICS, shown

    text = (ROOT / "README.md").read_text()
    sample = text.split("What the first line ends with", 1)[1].split("```text\n", 1)[1]
    rows = sample.split("```", 1)[0].split(" statistic ", 1)[1].splitlines()[1:]
    printed = [  # a simulated run has no link: its statistics are not counted, not shown
        name
        for name in shown(load_checked("brun2000").acceptance)
        if not STATISTICS[name].definition.startswith("Real-time link")
    ]
    assert [r.split()[0] for r in rows if r.strip()] == printed
