"""Run the obligations against a device: a result a line, and the JUnit file of them."""

from __future__ import annotations

import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from . import commands, jobs, wire  # noqa: F401  (they register their obligations)
from .client import Client, Target
from .registry import FAMILIES, OBLIGATIONS, Obligation


@dataclass(frozen=True)
class Result:
    obligation: Obligation
    verdict: str  # "held", "broken" or "not applicable"
    figure: str
    seconds: float
    tries: int


def reachable(t: Target) -> bool:
    """Whether anything answers a HELLO at the target (a CHALLENGE or a busy one)."""
    from ..link import protocol as P  # noqa: PLC0415

    c = Client(t)
    try:
        return c.ask(P.new_nonce(), timeout=2.0) is not None
    finally:
        c.close()


def run_one(o: Obligation, t: Target, tries: int = 2) -> Result:
    """One obligation; a broken one is probed once more (a datagram lost on a shared
    machine is not the device's fault), and reported broken only when broken twice."""
    if o.keyed_only and not t.key:
        return Result(o, "not applicable", "an unkeyed link", 0.0, 0)
    t0, attempt, first = time.monotonic(), 0, ""
    while attempt < tries:
        attempt += 1
        try:
            out = o.probe(t)
            verdict, figure = ("held" if out.held else "broken"), out.figure
        except Exception as exc:  # a probe that could not finish: the device did not answer
            verdict, figure = "broken", f"the probe could not finish: {exc}"
        time.sleep(0.05)  # the probe's session is over before the next one starts
        if verdict == "held":
            break
        first = first or figure
    if verdict == "held" and first:
        figure += f" (broken on the first try: {first})"
    return Result(o, verdict, figure, time.monotonic() - t0, attempt)


def run_all(t: Target, only: set[str] | None = None, report=None) -> list[Result]:
    order = list(FAMILIES)
    chosen = [o for o in sorted(OBLIGATIONS, key=lambda o: order.index(o.family))
              if not only or o.id in only or o.family in only]  # fmt: skip
    if any(o.family == "jobs" for o in chosen):
        jobs.job(1)  # the jobs' controller, designed now: a probe's session must not wait on it
    results = []
    for o in chosen:
        r = run_one(o, t)
        results.append(r)
        if report is not None:
            report(r)
    return results


def junit(results: list[Result], target: str, path: Path) -> None:
    broken = sum(r.verdict == "broken" for r in results)
    skipped = sum(r.verdict == "not applicable" for r in results)
    suite = ET.Element("testsuite", name=f"conformance {target}", tests=str(len(results)),
                       failures=str(broken), errors="0", skipped=str(skipped),
                       time=f"{sum(r.seconds for r in results):.3f}")  # fmt: skip
    for r in results:
        o = r.obligation
        case = ET.SubElement(suite, "testcase", classname=f"conformance.{o.family}",
                             name=f"{o.id} {o.text}", time=f"{r.seconds:.3f}")  # fmt: skip
        if r.verdict == "broken":
            ET.SubElement(case, "failure", message=r.figure).text = r.figure
        elif r.verdict == "not applicable":
            ET.SubElement(case, "skipped", message=r.figure)
        else:
            ET.SubElement(case, "system-out").text = r.figure
    ET.ElementTree(ET.Element("testsuites")).getroot().append(suite)
    root = ET.Element("testsuites")
    root.append(suite)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)


def markdown(results: list[Result], target: str) -> str:
    """The results as the table docs/conformance.md quotes."""
    held_n = sum(r.verdict == "held" for r in results)
    lines = [f"{held_n} of {len(results)} obligations held by {target}.", ""]
    lines += ["| id | family | obligation | verdict | figure |", "|---|---|---|---|---|"]
    for r in results:
        o = r.obligation
        lines.append(f"| {o.id} | {o.family} | {o.text} | {r.verdict} | {r.figure} |")
    return "\n".join(lines) + "\n"
