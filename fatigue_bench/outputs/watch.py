"""What ``fatigue-bench watch`` shows of a run in progress, read from its folder alone.

:func:`read_state` reads the run's record (the manifest and the rows of the cycles finished
so far), never writing anything and never locking: the run goes on undisturbed,
from any terminal or machine that sees the folder. :func:`render` draws it: progress,
cycles/s and the time left, the verdict so far and the latest breaches, small trends of
the key statistics (the load on the specimen first), and the link's timing on a bench run.
"""

from __future__ import annotations

import calendar
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from rich.console import Group
from rich.table import Table
from rich.text import Text

from ..campaign.acceptance import breaks
from ..profile.errors import InputError
from ..profile.schema import Limit
from ..spec.statistics import STATISTICS
from ..store.hold_request import held_now, held_seconds
from ..store.record import Manifest
from ..store.rundir import RunFolder

if TYPE_CHECKING:
    import pandas as pd

#: the trends shown, in this order, when the run has them (the load on the specimen first)
TRENDS = ("load_mae_n", "contact_peak_n", "force_peak_n", "pos_mae_mm", "force_mae_n",
          "force_max_err_n", "stiffness_ratio")  # fmt: skip
LINK = ("jitter_p99_us", "jitter_max_us", "late_commands", "lost_frames", "foreign_frames")
BARS = "▁▂▃▄▅▆▇█"
WIDTH = 40  # characters of a trend


@dataclass
class WatchState:
    folder: Path
    profile: str = ""
    status: str = "running"
    reason: str = ""
    planned: int = 0
    done: int = 0
    rate: float = math.nan  # cycles per second of this session
    limits: dict[str, Limit] = field(default_factory=dict)
    table: pd.DataFrame = field(default_factory=lambda: _empty_table())
    failing: int = 0
    breaches: list[tuple[int, str, float, str]] = field(default_factory=list)
    held: dict | None = None  # the hold the run is in now (fatigue-bench pause)
    live: pd.DataFrame | None = None  # the last cycle's sensed load and position

    @property
    def eta_s(self) -> float:
        left = self.planned - self.done
        return left / self.rate if self.rate > 0 and left > 0 else math.nan

    @property
    def running(self) -> bool:
        return self.status == "running"


def _utc(stamp) -> float:
    try:
        return float(calendar.timegm(time.strptime(stamp, "%Y-%m-%dT%H:%M:%SZ")))
    except (TypeError, ValueError):
        return math.nan


def _session(manifest: Manifest) -> tuple[float, float, int]:
    """When this session started and ended (epoch seconds; NaN: not yet), its first cycle."""
    if not manifest.sessions:
        return _utc(manifest.started_utc), math.nan, 1
    session = manifest.session
    start = _utc(session.started_utc or manifest.started_utc)
    return start, _utc(session.ended_utc), session.from_cycle


def read_state(folder: Path, before: WatchState | None = None, live: bool = False) -> WatchState:
    """The run in ``folder`` as its files say now (``before``: what to keep of a file
    caught being rewritten; ``live``: the last cycle's live trace too, to draw it)."""
    try:
        run = RunFolder.open(folder).read()
    except InputError:  # a file caught being replaced this instant: next time
        if before is not None:
            return before
        raise
    manifest = run.manifest
    s = WatchState(folder, manifest.profile, manifest.status, manifest.reason,
                   manifest.planned_cycles)  # fmt: skip
    if s.running and RunFolder(folder).lock.writer_alive() is False:
        again = RunFolder.open(folder).read().manifest  # (it may have ended just now)
        if again.status != "running":
            return read_state(folder, before, live)
        s.status = "crashed"  # the manifest says running, but its writer has died
        s.reason = (
            "no process writes it any more (its writer died without ending the "
            f"run); every completed cycle is kept: fatigue-bench run --resume {folder}"
        )
    s.limits = before.limits if before is not None else run.limits
    s.table = run.table()
    if not len(s.table) and before is not None:
        s.table = before.table
    s.done = int(s.table["cycle"].max()) if len(s.table) else 0
    t0, t1, first = _session(manifest)
    s.held = held_now(manifest) if s.running else None
    if s.done >= first and math.isfinite(t0):
        until = t1 if math.isfinite(t1) else time.time()
        until = _utc(s.held["from_utc"]) if s.held else until  # the time held is no cycle's
        busy = until - t0 - held_seconds(manifest)
        s.rate = (s.done - first + 1) / max(busy, 1.0)  # the stamps are whole seconds
    bad = np.zeros(len(s.table), bool)
    for name, lim in s.limits.items():
        if name not in s.table:
            continue
        values = s.table[name].to_numpy(dtype=float)
        hit = breaks(name, lim, values, s.table.get("in_contact_part"))
        bad |= hit
        for i in np.flatnonzero(hit)[-3:]:
            cycle = int(s.table["cycle"].iloc[i])
            s.breaches.append((cycle, name, float(values[i]), lim.text()))
    s.failing = int(bad.sum())
    s.breaches = sorted(s.breaches)[-3:]
    s.live = _live(folder) if live else None
    return s


def _empty_table() -> pd.DataFrame:
    import pandas as pd  # here: the run's display imports this module before its first cycle

    return pd.DataFrame()


def _live(folder: Path) -> pd.DataFrame | None:
    """The live trace the run replaces at most once a second (None: none, or caught being
    replaced; a run without a load cell has none to draw)."""
    try:
        live = RunFolder(folder).read_live()
    except (OSError, ValueError):
        return None
    return live if live is not None and live["load_meas_n"].notna().any() else None


def live_plots(live: pd.DataFrame, width: int, height: int = 14) -> Text:
    """The last cycle's load against displacement and against time, drawn in the
    terminal (plotext's braille plots), side by side in ``width`` columns."""
    import plotext as plt

    load = live["load_meas_n"].to_numpy(float)
    touch = np.abs(load) > 0.02 * np.nanmax(np.abs(load))  # the loop: the specimen loaded
    plt.clear_figure()
    plt.limitsize(False, False)  # the width asked, whatever plotext takes the terminal for
    plt.plotsize(width, height)  # the whole figure, before it is split
    plt.subplots(1, 2)
    plt.theme("clear")
    cycle = int(live["cycle"].iloc[0])
    plt.subplot(1, 1)
    plt.plot((live["y_meas_m"].to_numpy(float)[touch] * 1e3).tolist(), load[touch].tolist(),
             marker="braille")  # fmt: skip
    plt.title(f"cycle {cycle}: load (N) vs position (mm), loaded")
    plt.subplot(1, 2)
    plt.plot(live["t_s"].tolist(), load.tolist(), marker="braille", label="load")
    plt.plot(live["t_s"].tolist(), live["f_ref_n"].tolist(), marker="braille", label="asked")
    plt.title(f"cycle {cycle}: load (N) vs time (s)")
    return Text.from_ansi(plt.build())


def sparkline(values: np.ndarray, width: int = WIDTH) -> str:
    """The series in ``width`` characters (each the largest of its share of the cycles)."""
    v = values[np.isfinite(values)]
    if v.size == 0:
        return ""
    if v.size > width:
        v = np.array([chunk.max() for chunk in np.array_split(v, width)])
    low, high = float(v.min()), float(v.max())
    span = high - low
    idx = np.zeros(v.size, int) if span == 0 else np.round((v - low) / span * 7).astype(int)
    return "".join(BARS[i] for i in idx)


def _clock(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "-"
    seconds = int(seconds)
    h, rem = divmod(seconds, 3600)
    return f"{h}:{rem // 60:02d}:{rem % 60:02d}" if h < 48 else f"{seconds / 86400:.1f} days"


def rate_text(per_s: float) -> str:
    """Cycles per second, or seconds per cycle when a cycle takes longer than a second."""
    if not math.isfinite(per_s) or per_s <= 0:
        return "-"
    if per_s >= 10:
        return f"{per_s:.0f} cycles/s"
    return f"{per_s:.1f} cycles/s" if per_s >= 1 else f"{1 / per_s:.1f} s/cycle"


def verdict_text(s: WatchState) -> str:
    if not s.limits:
        return "nothing judged (the profile has no acceptance limits)"
    so_far = " so far" if s.running else ""
    if not s.failing:
        return f"every cycle{so_far} passes ({len(s.limits)} limits)"
    return f"{s.failing} of {s.done} cycles{so_far} fail a limit"


def held_text(s: WatchState) -> str:
    """'paused for 0:03:12 (after cycle 12, under-control)', or '' when not held."""
    if s.held is None:
        return ""
    since = time.time() - _utc(s.held.get("from_utc"))
    return (f"paused for {_clock(max(since, 0.0))} (after cycle {s.held.get('after_cycle')}, "
            f"{s.held.get('mode')})")  # fmt: skip


def progress_line(s: WatchState) -> str:
    """One line of progress, for a watch written to a pipe or a file."""
    state = held_text(s) or f"time left {_clock(s.eta_s)}"
    return (f"{s.profile}  {s.done}/{s.planned} cycles  {rate_text(s.rate)}  {state}  "
            f"{verdict_text(s)}")  # fmt: skip


def render(s: WatchState, plots: bool = False, width: int = 100) -> Group:
    """The view of the run (``plots``: the last cycle's load drawn, ``width`` columns)."""
    head = Text(f"{s.profile}  {s.done}/{s.planned} cycles  {rate_text(s.rate)}  ")
    head.append(f"time left {_clock(s.eta_s)}  " if s.running and not s.held else "")
    head.append(held_text(s) or s.status, style="bold yellow" if s.held else "bold")
    verdict = Text(verdict_text(s), style="red" if s.failing else "green")
    parts = [head, verdict]
    for cycle, name, value, limit in s.breaches:
        parts.append(Text(f"  cycle {cycle}: {name} = {value:.4g} (limit {limit})", style="red"))
    trends = Table(box=None, show_header=False, pad_edge=False)
    for name in [n for n in TRENDS if n in s.table and s.table[n].notna().any()][:6]:
        values = s.table[name].to_numpy(dtype=float)
        lim = s.limits.get(name)
        trends.add_row(
            f"{name} ({STATISTICS[name].unit})",
            sparkline(values),
            f"last {values[-1]:.4g}" + (f"  limit {lim.text()}" if lim is not None else ""),
        )
    parts.append(trends)
    if plots and s.live is not None:
        parts.append(live_plots(s.live, width))
    link = [n for n in LINK if n in s.table and s.table[n].notna().any()]
    if link:
        last = s.table.iloc[-1]
        worst = s.table[link].max()
        parts.append(Text("link: " + ", ".join(
            f"{n} {last[n]:.0f} (worst {worst[n]:.0f})" for n in link)))  # fmt: skip
    if not s.running:
        end = f"{s.status}: {s.reason}" if s.reason else s.status
        parts.append(Text(f"{end} - {s.done}/{s.planned} cycles in {s.folder}", style="bold"))
    return Group(*parts)
