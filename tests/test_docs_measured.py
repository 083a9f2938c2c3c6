"""Figures the documents quote stay those of the code under them.

A quoted figure carries a marker just above it, in README.md or docs/*.md:

    <!-- measured: python benchmarks/X.py | on: 4eb7a69 | depends: fatigue_bench/control -->

``on`` is the commit the benchmark ran on, ``depends`` the paths whose code made the
figures. The test fails when any of those paths differs between that commit and the
working tree: the figures are then of other code, and the marker's command must be run
again and its figures quoted with the new commit. Without git history (an archive, a
shallow clone that lacks the commit) there is nothing to compare, and the test says so.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MARKER = re.compile(r"<!-- measured: (?P<cmd>[^|]+?) \| on: (?P<on>[0-9a-f]{7,40}) \| "
                    r"depends: (?P<deps>[^>]+?) -->")  # fmt: skip


def markers() -> list[tuple[str, int, dict]]:
    out = []
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for n, line in enumerate(page.read_text().splitlines(), 1):
            for m in MARKER.finditer(line):
                out.append((f"{page.relative_to(ROOT)}:{n}", n, m.groupdict()))
    return out


def _git(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)


def test_every_marker_is_well_formed():
    found = markers()
    assert found, "no document marks a measured figure"
    text = "\n".join(p.read_text() for p in [ROOT / "README.md", *(ROOT / "docs").glob("*.md")])
    # a marker the pattern does not read is a figure left unchecked
    assert text.count("<!-- measured:") == len(found)
    for where, _, m in found:
        for dep in m["deps"].split():
            assert (ROOT / dep).exists(), f"{where}: depends on {dep}, which does not exist"


MARKERS = markers()


@pytest.mark.parametrize("where,line,marker", MARKERS, ids=[w for w, _, _ in MARKERS])
def test_a_quoted_figure_is_of_the_code_under_it(where, line, marker):
    if shutil.which("git") is None or _git("rev-parse", "--git-dir").returncode != 0:
        pytest.skip("not a git checkout: no history to compare the figures' commit with")
    on = marker["on"]
    if _git("cat-file", "-e", f"{on}^{{commit}}").returncode != 0:
        pytest.skip(f"commit {on} is not in this clone's history (a shallow clone?)")
    deps = marker["deps"].split()
    diff = _git("diff", "--stat", on, "--", *deps)
    assert diff.returncode == 0, diff.stderr
    assert not diff.stdout.strip(), (
        f"{where} quotes `{marker['cmd']}` as measured on {on}, but the code under it has "
        f"changed since:\n{diff.stdout}\nrun it again and quote its figures with the new "
        "commit in the marker"
    )
