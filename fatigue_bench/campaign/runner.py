"""Run a campaign into a run folder: cycle after cycle, streamed to disk, resumable.

The runner owns the loop and the files; it knows nothing of the terminal (the
CLI passes ``on_cycle`` for progress and ``should_stop`` for signals).
"""

from __future__ import annotations

import importlib.metadata as md
import math
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..profile.loader import dump_profile
from ..profile.schema import Profile
from .acceptance import Violation, cycle_violations, verdict
from .damage import failure_reason
from .engine import CycleResult, SimulatedBench
from .kernel import REC_NAMES
from .rundir import RunFolder, utc_now, write_json_atomic
from .schedule import traced_cycles
from .summary import aggregates

PARQUET_EVERY = 100  # cycles between atomic rewrites of cycles.parquet
STATE_HEAD = 3  # a state record: worst cycle, worst value, reference stiffness, then the bench
DEPENDENCIES = (
    "numpy",
    "scipy",
    "numba",
    "pandas",
    "pyarrow",
    "pydantic",
    "PyYAML",
    "typer",
    "rich",
    "matplotlib",
)

COMPLETED, FAILED_ACCEPTANCE, INTERRUPTED, ABORTED = (
    "completed",
    "failed-acceptance",
    "interrupted",
    "aborted",
)


def _versions() -> dict[str, str]:
    out = {}
    for name in DEPENDENCIES:
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            out[name] = "not installed"
    return out


@dataclass
class Progress:
    """What the display needs after each cycle."""

    done: int
    planned: int
    first_cycle: int
    started: float
    worst_name: str
    worst_value: float = float("nan")
    worst_cycle: int = 0
    failing: int = 0
    last: dict = field(default_factory=dict)
    new_violations: list[Violation] = field(default_factory=list)


@dataclass
class RunOutcome:
    status: str
    reason: str
    folder: Path
    completed: int
    planned: int
    verdict: dict
    summary: dict


def trace_columns(
    result: CycleResult, bench: SimulatedBench, n: int | None = None
) -> dict[str, np.ndarray]:
    """The trace of a cycle: references and recorded signals (the first ``n`` samples)."""
    ref = bench.reference
    cols = {
        "t_s": ref.t,
        "y_d_m": ref.y_d,
        "v_d_m_s": ref.v_d,
        "a_d_m_s2": ref.a_d,
        "j_d_m_s3": ref.j_d,
        "f_d_n": ref.f_d,
        "p_pd_pa": ref.p_pd,
        "p_nd_pa": ref.p_nd,
        "u_d_v": ref.u_d,
    }
    n = ref.n if n is None else n
    cols = {k: v[:n] for k, v in cols.items()}
    for i, name in enumerate(REC_NAMES):
        cols[name] = result.record[:n, i].copy()
    return cols


class CampaignRunner:
    """Runs ``planned`` cycles of ``profile`` into ``folder`` (new, or resumed)."""

    def __init__(
        self,
        profile: Profile,
        folder: RunFolder,
        planned: int,
        resume: bool = False,
        command: str = "",
        bench_factory=SimulatedBench,
        plant: str = "simulated",
    ):
        """``bench_factory(profile)`` makes the bench (simulated, or behind a real-time link:
        anything with ``run_cycle``, ``snapshot``, ``restore``, ``snapshot_size``)."""
        self.bench_factory = bench_factory
        self.plant = plant
        self.profile = profile
        self.folder = folder
        self.planned = planned
        self.resume = resume
        self.command = command
        self.worst_name = profile.campaign.worst_statistic
        self.scheduled = traced_cycles(
            planned,
            profile.campaign.trace_schedule,
            profile.campaign.trace_cycles,
            profile.campaign.trace_every,
        )

    # --- setup -----------------------------------------------------------------
    def _start(self) -> tuple[SimulatedBench, dict, dict]:
        bench = self.bench_factory(self.profile)
        now = utc_now()
        size = STATE_HEAD + bench.snapshot_size
        if self.resume:
            manifest = self.folder.read_manifest()
            rec = self.folder.last_state(size)  # RunFolder.open checked it is there
            if rec is not None:
                bench.restore(rec[STATE_HEAD:])
            worst_c = int(rec[0]) if rec is not None else 0
            ckpt = {
                "worst": {"cycle": worst_c, "value": float(rec[1]) if worst_c else None},
                "reference_stiffness": float(rec[2]) if rec is not None else float("nan"),
            }
            manifest["sessions"].append(
                {"started_utc": now, "from_cycle": bench.next_cycle, "plant": self.plant}
            )
            manifest["planned_cycles"] = self.planned
        else:
            (self.folder.path / "profile.yaml").write_text(dump_profile(self.profile))
            manifest = {
                "tool": "fatigue-bench",
                "version": __version__,
                "python": sys.version.split()[0],
                "platform": platform.platform(),
                "dependencies": _versions(),
                "profile": self.profile.name,
                "seed": self.profile.campaign.seed,
                "plant": self.plant,
                "state_record_size": STATE_HEAD + bench.snapshot_size,
                "state_head": STATE_HEAD,
                "planned_cycles": self.planned,
                "completed_cycles": 0,
                "status": "running",
                "reason": "",
                "started_utc": now,
                "ended_utc": None,
                "sessions": [{"started_utc": now, "from_cycle": 1, "plant": self.plant}],
                "command": self.command,
            }
            ckpt = {"worst": {"cycle": 0, "value": None}, "reference_stiffness": float("nan")}
        self.folder.open_state(size)
        if not self.resume:
            self.folder.append_state(np.concatenate([[0.0, np.nan, np.nan], bench.snapshot()]))
        self.folder.open_journal(bench.next_cycle - 1)
        self.folder.write_manifest(manifest)
        return bench, manifest, ckpt

    # --- the loop --------------------------------------------------------------
    def run(
        self,
        should_stop: Callable[[], bool] = lambda: False,
        on_cycle: Callable[[Progress], None] | None = None,
    ) -> RunOutcome:
        bench, manifest, ckpt = self._start()
        worst = ckpt["worst"]
        prog = Progress(
            bench.next_cycle - 1,
            self.planned,
            bench.next_cycle,
            time.perf_counter(),
            self.worst_name,
            worst["value"] if worst["value"] is not None else float("nan"),
            worst["cycle"],
        )
        if bench.next_cycle > 1:
            prog.failing = int(self._failing_so_far())
        status, reason = COMPLETED, ""
        end = {"how": "run-out", "cycle": None, "reason": ""}
        limits = self.profile.acceptance
        ref_k = ckpt["reference_stiffness"]
        ref_cycle = self.profile.campaign.reference_cycle
        dmg = self.profile.bench.structure.damage
        plateau = self.profile.references.force.plateau_n
        try:
            while bench.next_cycle <= self.planned:
                if should_stop():
                    status, reason = INTERRUPTED, "interrupted by a signal (Ctrl-C or SIGTERM)"
                    break
                result = bench.run_cycle()
                n, stats = result.cycle, result.stats
                if n == ref_cycle:
                    ref_k = stats["stiffness_n_mm"]
                if n >= ref_cycle and math.isfinite(ref_k) and ref_k > 0:
                    stats["stiffness_ratio"] = stats["stiffness_n_mm"] / ref_k
                violations = cycle_violations(stats, limits)
                stops = [v for v in violations if limits[v.statistic].action == "stop"]
                failed = (
                    failure_reason(
                        stats["stiffness_ratio"],
                        stats["force_peak_n"],
                        plateau,
                        dmg.failure_stiffness_ratio,
                        dmg.failure_load_ratio,
                    )
                    if bench.ages
                    else ""
                )
                if failed:
                    end = {"how": "specimen-failure", "cycle": n, "reason": failed}
                elif stops:
                    v = stops[0]
                    end = {
                        "how": "limit-stop",
                        "cycle": n,
                        "reason": f"{v.statistic} = {v.value:.4g} breaks its limit {v.limit} "
                        "(action: stop)",
                    }
                self.folder.append(stats)
                value = stats[self.worst_name]
                new_worst = not math.isnan(value) and (
                    worst["value"] is None or value > worst["value"]
                )
                if n in self.scheduled or new_worst or end["cycle"] == n:
                    self.folder.write_trace(n, trace_columns(result, bench))
                if new_worst:
                    old = worst["cycle"]
                    if old and old not in self.scheduled:
                        self.folder.trace_path(old).unlink(missing_ok=True)
                    worst = {"cycle": n, "value": value}
                self.folder.append_state(
                    np.concatenate(
                        [[float(worst["cycle"]), worst["value"], ref_k], bench.snapshot()]
                    )
                )
                if n % PARQUET_EVERY == 0:
                    self.folder.write_parquet()
                prog.done = n
                prog.last = stats
                prog.worst_value, prog.worst_cycle = worst["value"], worst["cycle"]
                prog.new_violations = violations
                prog.failing += bool(violations)
                if on_cycle is not None:
                    on_cycle(prog)
                if end["cycle"] is not None:
                    break
        except Exception as exc:  # keep every completed cycle, say why, allow resume
            status, reason = ABORTED, f"{type(exc).__name__}: {exc}"
            part = getattr(bench, "partial", None)
            if part is not None:  # the cycle a safety stop cut short
                cyc, rec = part
                cols = trace_columns(CycleResult(cyc, {}, rec), bench, len(rec))
                self.folder.write_trace_named(f"cycle-{cyc:06d}-partial", cols)
        finally:
            self.folder.close_journal()
            self.folder.close_state()
            if hasattr(bench, "close"):
                bench.close()  # a real bench: ask it for its safe state
        if status != COMPLETED:
            end = {"how": status, "cycle": bench.next_cycle - 1, "reason": reason}
        return self._finish(bench, manifest, status, reason, worst, end)

    def _failing_so_far(self) -> int:
        table = self.folder.table()
        return verdict(table, self.profile.acceptance)["failing_cycles"] if len(table) else 0

    # --- the end ---------------------------------------------------------------
    def _finish(self, bench, manifest, status, reason, worst, end) -> RunOutcome:
        table = self.folder.write_parquet()
        ver = verdict(table, self.profile.acceptance)
        if status == COMPLETED and not ver["passed"]:
            status = FAILED_ACCEPTANCE
            reason = f"{ver['failing_cycles']} of {len(table)} cycles fail the acceptance limits"
        if end["how"] == "run-out":
            end["cycle"] = int(len(table))
            end["reason"] = f"run-out: {len(table)} cycles without failure"
        if end["how"] in ("specimen-failure", "limit-stop"):
            reason = f"{end['reason']} at cycle {end['cycle']}" + (f"; {reason}" if reason else "")
        summary = {
            "profile": self.profile.name,
            "status": status,
            "end": end,
            "completed_cycles": int(len(table)),
            "planned_cycles": self.planned,
            "partial": len(table) < self.planned,
            "worst": {"statistic": self.worst_name, **worst},
            "statistics": aggregates(table),
            "acceptance": ver,
            "traces": sorted(p.name for p in self.folder.traces.glob("cycle-*.parquet")),
        }
        write_json_atomic(self.folder.summary_path, summary)
        now = utc_now()
        manifest.update(
            status=status,
            reason=reason,
            completed_cycles=int(len(table)),
            ended_utc=now,
            end=end,
        )
        manifest["sessions"][-1].update(ended_utc=now, to_cycle=bench.next_cycle - 1, status=status)
        if getattr(bench, "homing", None):  # a real bench brought to the start first
            manifest["sessions"][-1]["homing"] = bench.homing
        self.folder.write_manifest(manifest)
        return RunOutcome(
            status, reason, self.folder.path, int(len(table)), self.planned, ver, summary
        )
