"""The acceptance verdict of a run as JUnit XML, for CI test reporters (GitLab, Jenkins,
GitHub): one test case per acceptance limit, failed with the cycles that broke it, plus
one for the run itself (an aborted or interrupted run is an error)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from datetime import datetime
from pathlib import Path

from ..profile.schema import limit_text
from ..store.rundir import RunFolder

#: how many failing cycles a failure message lists
LISTED = 20


def _bounds(lim: dict) -> str:
    return limit_text(lim.get("min"), lim.get("max"))


def _within(lim: dict) -> str:
    """The limit as a test case's name says it: ``within [245, 255]``, ``<= 1.6``."""
    text = _bounds(lim)
    return f"within {text}" if text.startswith("[") else text


def _seconds(started: str, ended: str) -> str:
    """The wall time between two ISO-8601 UTC stamps of the manifest, as JUnit's ``time``."""
    try:
        t0, t1 = (datetime.fromisoformat(t.replace("Z", "+00:00")) for t in (started, ended))
    except (TypeError, ValueError):
        return "0"
    return f"{max((t1 - t0).total_seconds(), 0.0):.3f}"


def junit_xml(summary: dict, run_dir: Path, reason: str = "", started: str = "",
              ended: str = "") -> ET.ElementTree:  # fmt: skip
    """The JUnit document of a run's summary (``reason``: why it stopped;
    ``started``/``ended``: the manifest's UTC stamps, for the suite's time)."""
    acc = summary.get("acceptance") or {}
    limits = acc.get("limits") or {}
    name = f"fatigue-bench {summary.get('profile', run_dir.name)}"
    wall = _seconds(started, ended)
    suite = ET.Element("testsuite", name=name, tests=str(len(limits) + 1), time=wall)
    if started:
        suite.set("timestamp", started.rstrip("Z"))
    failures = errors = skipped = 0
    status = summary.get("status", "")
    run_case = ET.SubElement(suite, "testcase", classname="run", name="campaign", time=wall)
    done, planned = summary.get("completed_cycles", 0), summary.get("planned_cycles", 0)
    if status in ("aborted", "interrupted"):
        errors += 1
        reason = reason or (summary.get("end") or {}).get("reason", status)
        first = reason.strip().splitlines()[0] if reason.strip() else status
        e = ET.SubElement(run_case, "error", type=status, message=f"{status}: {first}")
        e.text = f"{reason}\n{done} of {planned} cycles completed in {run_dir}"
    ET.SubElement(run_case, "system-out").text = f"{done}/{planned} cycles in {run_dir}"
    for stat, lim in limits.items():
        case = ET.SubElement(suite, "testcase", classname="acceptance",
                             name=f"{stat} {_within(lim)}")  # fmt: skip
        judged, bad = lim.get("judged_cycles", 0), lim.get("failing_cycles", 0)
        if judged == 0:
            skipped += 1
            ET.SubElement(case, "skipped", message=f"{stat} was not measured on this bench")
        elif bad:
            failures += 1
            cycles = lim.get("first_failing", [])[:LISTED]
            more = "" if bad <= len(cycles) else f" and {bad - len(cycles)} more"
            worst = lim.get("worst_value")
            text = (f"{bad} of {judged} cycles beyond {_bounds(lim)}: cycles "
                    f"{', '.join(map(str, cycles))}{more}; worst {worst:g}")  # fmt: skip
            f = ET.SubElement(case, "failure", type="acceptance", message=text)
            f.text = text
    suite.set("failures", str(failures))
    suite.set("errors", str(errors))
    suite.set("skipped", str(skipped))
    root = ET.Element(
        "testsuites",
        {k: suite.get(k) for k in ("tests", "failures", "errors", "time")},
        name="fatigue-bench",
    )
    root.append(suite)
    ET.indent(root)
    return ET.ElementTree(root)


def write_junit(run_dir: Path, path: Path) -> Path:
    """Write the JUnit XML of the run in ``run_dir`` to ``path``."""
    run = RunFolder.open(run_dir).read(finished=True)
    m = run.manifest
    path.parent.mkdir(parents=True, exist_ok=True)
    tree = junit_xml(run.summary.dump(), run_dir, m.reason, m.started_utc or "",
                     m.ended_utc or "")  # fmt: skip
    tree.write(path, encoding="utf-8", xml_declaration=True)
    return path
