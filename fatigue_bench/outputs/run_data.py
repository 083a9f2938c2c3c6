"""A run folder as the reports read it: manifest, summary, table, traces, resolved profile.

Everything is read from what the folder stores, so a report can be rebuilt at any time
without re-running, and a partial or interrupted run gets a report that says so.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ..profile.errors import InputError
from ..store.files import writer_of
from . import plots

VERDICT = {
    "completed": ("pass", "Completed: every cycle passed its acceptance limits"),
    "failed-acceptance": ("fail", "Completed, but failed acceptance"),
    "interrupted": ("partial", "Interrupted: a partial run"),
    "aborted": ("partial", "Aborted: a partial run"),
    "running": ("partial", "Still running, or stopped without closing (a crash): a partial run"),
}


@dataclass
class RunData:
    path: Path
    manifest: dict
    summary: dict
    table: pd.DataFrame
    profile_text: str
    writer: str = ""  # the process writing the run as it was read ('': none)

    @property
    def verdict(self) -> tuple[str, str]:
        """The run's standing: a CSS class and its words (a run still being written says
        so, whatever its last summary says)."""
        if self.writer:
            return ("partial", f"In progress: drawn while {self.writer} writes the run; draw "
                    "the report again when it ends")  # fmt: skip
        return VERDICT.get(self.manifest.get("status", "running"), VERDICT["running"])

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def contact_label(self) -> str:
        """What the traces' contact force is: the simulation's truth or a bench's load cell."""
        plant = self.manifest.get("plant", "simulated")
        if plant == "simulated":
            return plots.TRUE_CONTACT
        return "load cell" if plant.startswith("udp://") else "contact force (from the plant)"

    @property
    def limits(self) -> dict[str, dict]:
        return {
            k: {"min": v["min"], "max": v["max"]}
            for k, v in self.summary["acceptance"]["limits"].items()
        }


def load_run(path: Path) -> RunData:
    """Read a run folder (raises :class:`InputError` if it is not one)."""
    need = ["manifest.json", "summary.json", "cycles.parquet", "profile.yaml"]
    missing = [n for n in need if not (path / n).is_file()]
    if (path / "sweep.json").is_file():
        raise InputError.single(
            str(path),
            f"is a sweep folder, not a run: 'fatigue-bench sweep' wrote its report, "
            f"{path / 'report.html'}; each variant's run folder is under {path / 'variants'}",
        )
    if not path.is_dir() or missing:
        raise InputError.single(
            str(path),
            "is not a run folder written by 'fatigue-bench run'"
            + (f" ({', '.join(missing)} missing)" if path.is_dir() else ""),
        )
    try:
        return RunData(
            path,
            json.loads((path / "manifest.json").read_text()),
            json.loads((path / "summary.json").read_text()),
            pd.read_parquet(path / "cycles.parquet"),
            (path / "profile.yaml").read_text(),
            writer_of(path),
        )
    except (OSError, ValueError) as exc:
        raise InputError.single(str(path), f"cannot be read: {exc}") from None


def traced_in(run_dir: Path) -> set[int]:
    """Cycles with a complete stored trace (not the partial trace of a cycle cut short)."""
    return {
        int(p.stem[6:])
        for p in (run_dir / "traces").glob("cycle-*.parquet")
        if p.stem[6:].isdigit()
    }


def report_cycles(run: RunData) -> list[int]:
    """Cycles whose figures the report shows: first, last, worst, and listed ones."""
    traced = traced_in(run.path)
    done = run.summary["completed_cycles"]
    want = [1, done, int(run.summary.get("worst", {}).get("cycle") or 0)]
    try:
        import yaml

        want += list(yaml.safe_load(run.profile_text)["campaign"].get("trace_cycles", []))
    except Exception:  # noqa: BLE001  (the profile is for display only here)
        pass
    out = []
    for c in want:
        if c in traced and c not in out:
            out.append(c)
    return out


def _u_max(run: RunData) -> float:
    import yaml

    return float(yaml.safe_load(run.profile_text)["bench"]["valve"]["u_max_v"])


def writable_dir(path: Path) -> Path:
    """``path``, created with its parents, or an :class:`InputError` that says why not."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError.single(str(path), f"cannot be created: {exc.strerror or exc}") from None
    return path
