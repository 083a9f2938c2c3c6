"""The loads a fatigue lab runs, against the goals of issue 31 (printed, never asserted).

A sine at R = 0.1 between 25 and 250 N on the `specimen` card (the bundled `sine`
profile: the carriage lands, ramps to the peak, runs its load cycles, releases), on the
simulated bench, at each frequency with and without the peak-valley compensation:

* the load cycles it takes until every later peak and valley is within 1 % of its
  target (% of the 225 N range), counted over the campaign's load cycles in order;
* the worst miss after that, and the share of load cycles beyond 1 %.

The highest frequency where the compensated test settles within 10 load cycles and holds
is printed with the goal. `--long N` runs N load cycles at that frequency, and at each
lower one until N hold within 1 % after the first 10 (the goal: 10,000; the highest
frequency that holds them is printed). The bundled `blocks` programme (250-25 N and
150-15 N, five load cycles each, twice per approach) gives each block's worst peak and
valley from its fifth load cycle on (`--blocks N` approaches, at each of `--block-hz`:
0.5, 0.75, 1 and 2 Hz). The bundled `history` runs its 10,000 turning points (500
approaches of 20) and the rainflow count of the measured load over them is held against
the commanded history's, in damage at m = 5 (`--history N` approaches; 0 skips it).
`--contact SEGMENTS PER_SEGMENT HZ` runs the bundled `in-contact` test (10^6 load cycles
by default), interrupted and resumed, for the journal's memory and resume time.
`--stiction 25 35 45` runs 3000 load cycles at 1 Hz on plants of those static frictions
(what bounds the frequency below the valve's). First, Miner's sum at failure of
`ageing-specimen` and of `studies/sn-curve.yaml`'s failed specimens (`--no-miner` skips
it).

    python benchmarks/waveforms.py                 # 0.5-5 Hz, 60 load cycles each
    python benchmarks/waveforms.py --long 10000    # and 10,000 from the best frequency down
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import fatigue_bench  # noqa: E402

fatigue_bench.configure_cache()

from fatigue_bench.campaign import assembly  # noqa: E402
from fatigue_bench.campaign.inputs import apply_checked, load_checked  # noqa: E402
from fatigue_bench.control.record import REC  # noqa: E402
from fatigue_bench.fatigue.counting import RainflowCounter  # noqa: E402
from fatigue_bench.measure.load_cycles import (  # noqa: E402
    errors_pct,
    history_window,
    settled,
)
from fatigue_bench.measure.statistics import (  # noqa: E402
    load_shift_s,
    load_signal,
    measured_load_cycles,
)
from fatigue_bench.sim.simulated import SimulatedBench  # noqa: E402

FREQUENCIES = (0.5, 0.75, 1.0, 2.0, 3.0, 4.0, 5.0)
TOLERANCE_PCT = 1.0
SETTLE_GOAL = 10


def misses(frequency_hz: float, load_cycles: int, compensated: bool, per_approach: int = 10,
           plant: dict | None = None) -> np.ndarray:  # fmt: skip
    """Each load cycle's worse miss (peak or valley, % of the range), in order (``plant``:
    ``plant.*`` keys of the bench the simulation runs, the controller keeping the card)."""
    prof = apply_checked(load_checked("sine"), {
        "references.force.waveform.frequency_hz": frequency_hz,
        "references.force.waveform.cycles": per_approach,
        "references.force.waveform.compensation.enabled": compensated, **(plant or {})},
        "benchmark")  # fmt: skip
    ctl, bench = assembly.controller(prof), SimulatedBench(prof)
    m = assembly.measuring(prof, True)
    out = []
    for cycle in range(1, int(np.ceil(load_cycles / per_approach)) + 1):
        rec = np.zeros((ctl.reference.n, REC.size))
        bench.run_cycle(cycle, ctl, rec)
        peaks, valleys = measured_load_cycles(rec, ctl.reference, m)
        e_peak, e_valley = errors_pct(peaks, valleys, m.targets)
        # load cycle i: from peak i through valley i to peak i + 1
        out += list(np.maximum(np.abs(e_valley), np.abs(e_peak[1:])))
    return np.array(out[:load_cycles])


def stiction(frequency_hz: float, load_cycles: int, static_n: list[float]) -> None:
    """What bounds the frequency below the valve's: ``load_cycles`` at ``frequency_hz`` on
    plants whose static friction is each of ``static_n`` (the controller on the card)."""
    print(f"the sine at {frequency_hz:g} Hz, {load_cycles} load cycles, on plants of another "
          "static friction (the controller designed on the card's 35 N, Coulomb 25 N):")
    for fs in static_n:
        miss = misses(frequency_hz, load_cycles, True, plant={"plant.friction.static_n": fs})
        late = miss[SETTLE_GOAL:]
        print(f"  static friction {fs:g} N: {int((late > TOLERANCE_PCT).sum())} beyond 1 % after "
              f"the first {SETTLE_GOAL} (worst {late.max():.2f} %), the 99th percentile "
              f"{np.percentile(miss, 99):.2f} %, median {np.median(miss):.2f} %")  # fmt: skip


def settled_after(miss: np.ndarray) -> int | None:
    """Load cycles until every later one is within the tolerance (None: never)."""
    bad = np.flatnonzero(miss > TOLERANCE_PCT)
    if bad.size == 0:
        return 0
    return None if bad[-1] == miss.size - 1 else int(bad[-1] + 1)


def sweep(load_cycles: int) -> float | None:
    print(f"sine at R = 0.1, 25-250 N, on the specimen card (simulated), {load_cycles} load "
          f"cycles, 10 per approach; misses in % of the 225 N range")  # fmt: skip
    print(f"  {'f (Hz)':>6}  {'compensation':>12}  {'settled after':>13}  {'worst after':>11}  "
          f"{'beyond 1 %':>10}  {'wall (s)':>8}")  # fmt: skip
    best = None
    for f in FREQUENCIES:
        for comp in (False, True):
            t0 = time.perf_counter()
            miss = misses(f, load_cycles, comp)
            wall = time.perf_counter() - t0
            n = settled_after(miss)
            worst = float(miss[n:].max()) if n is not None and n < miss.size else float("nan")
            shown = "never" if n is None else f"{n} cycles"
            print(f"  {f:>6g}  {'on' if comp else 'off':>12}  {shown:>13}  {worst:>10.2f}%  "
                  f"{np.mean(miss > TOLERANCE_PCT):>9.1%}  {wall:>8.1f}")  # fmt: skip
            if comp and n is not None and n <= SETTLE_GOAL:
                best = f
    return best


def block_misses(approaches: int, frequency_hz: float) -> dict:
    """Per block of the bundled `blocks` programme: every peak's and valley's miss (% of
    the block's range) over ``approaches`` approaches, all and from its fifth load cycle."""
    prof = apply_checked(load_checked("blocks"), {
        "references.force.waveform.frequency_hz": frequency_hz}, "benchmark")  # fmt: skip
    ctl, bench = assembly.controller(prof), SimulatedBench(prof)
    m = assembly.measuring(prof, True)
    tg = m.targets
    late_p, late_v = settled(tg)
    peak_block = np.r_[-1, tg.block]  # peak i ends load cycle i - 1; peak 0: the hold's
    out = {b: {"peaks": [], "peaks_settled": [], "valleys": [], "valleys_settled": []}
           for b in range(tg.n_blocks)}  # fmt: skip
    for cycle in range(1, approaches + 1):
        rec = np.zeros((ctl.reference.n, REC.size))
        bench.run_cycle(cycle, ctl, rec)
        e_p, e_v = errors_pct(*measured_load_cycles(rec, ctl.reference, m), tg)
        for b, o in out.items():
            o["peaks"] += list(np.abs(e_p[peak_block == b]))
            o["peaks_settled"] += list(np.abs(e_p[(peak_block == b) & late_p]))
            o["valleys"] += list(np.abs(e_v[tg.block == b]))
            o["valleys_settled"] += list(np.abs(e_v[(tg.block == b) & late_v]))
    levels = {b: (tg.peaks[1:][tg.block == b][0], tg.valleys[tg.block == b][0]) for b in out}
    return {"levels": levels, "misses": {b: {k: np.array(v) for k, v in o.items()}
                                         for b, o in out.items()}}  # fmt: skip


def blocks(approaches: int, frequencies: list[float]) -> None:
    print(f"block programme `blocks` (5 load cycles at each level, twice per approach), "
          f"{approaches} approaches; misses in % of each block's range")  # fmt: skip
    print(f"  {'f (Hz)':>6}  {'block':>12}  {'peaks: all':>10}  {'from 5th':>8}  "
          f"{'beyond 1 %':>10}  {'valleys: all':>12}  {'from 5th':>8}")  # fmt: skip
    verdicts = []
    for f in frequencies:
        r = block_misses(approaches, f)
        ok = True
        for b, o in r["misses"].items():
            hi, lo = r["levels"][b]
            late = o["peaks_settled"]
            ok &= bool(late.max() <= TOLERANCE_PCT)
            print(f"  {f:>6g}  {f'{hi:g}-{lo:g} N':>12}  {o['peaks'].max():>9.2f}%  "
                  f"{late.max():>7.2f}%  {np.mean(late > TOLERANCE_PCT):>9.1%}  "
                  f"{o['valleys'].max():>11.2f}%  {o['valleys_settled'].max():>7.2f}%")  # fmt: skip
        verdicts.append((f, ok))
    held = [f for f, ok in verdicts if ok]
    print("goal: a two-level block programme, each block's peaks within 1 % from its fifth "
          "load cycle: " + (f"met at {', '.join(f'{f:g}' for f in held)} Hz" if held else "MISSED")
          + ("" if len(held) == len(verdicts) else
             f" (missed at {', '.join(f'{f:g}' for f, ok in verdicts if not ok)} Hz)"))


def _damage(counter: RainflowCounter, closed: list, m: float) -> float:
    """``sum n S^m`` of a streamed count: its closed cycles and its residue as halves."""
    closed = np.vstack(closed) if closed else np.zeros((0, 2))
    ranges = np.abs(closed[:, 1] - closed[:, 0])
    return float(np.sum(ranges**m) + 0.5 * np.sum(counter.residue_ranges() ** m))


def history(approaches: int) -> None:
    """The bundled `history` for ``approaches`` approaches: the rainflow count of the
    measured load over every approach's turning points, streamed, against the count of
    the commanded turning points, in damage at the history's exponent."""
    prof = load_checked("history")
    h = prof.references.force.waveform.history
    ctl, bench = assembly.controller(prof), SimulatedBench(prof)
    m = assembly.measuring(prof, True)
    span = max(h.points_n) - min(h.points_n)
    # both counted in 1 N classes (a smaller swing is not a cycle)
    counters = [RainflowCounter(0.0, 1.2 * span, int(np.ceil(1.2 * span))) for _ in range(2)]
    closed: list[list] = [[], []]
    worst_tp = []
    t0 = time.perf_counter()
    for cycle in range(1, approaches + 1):
        ctl.prepare(cycle)
        m = replace(m, targets=ctl.reference.cycles)
        rec = np.zeros((ctl.reference.n, REC.size))
        bench.run_cycle(cycle, ctl, rec)
        ref = ctl.reference
        measured, commanded = history_window(load_signal(rec, m, ref), ref,
                                             load_shift_s(rec, ref))  # fmt: skip
        for i, seq in enumerate((measured, commanded)):
            closed[i].append(counters[i].add(seq))
        e_p, e_v = errors_pct(*measured_load_cycles(rec, ref, m), m.targets)
        worst_tp.append(max(np.nanmax(np.abs(e_p[1:])), np.nanmax(np.abs(e_v))))
    d_meas, d_cmd = (_damage(counters[i], closed[i], h.damage_exponent) for i in (0, 1))
    err = 100.0 * (d_meas - d_cmd) / d_cmd
    points = approaches * h.per_approach
    print(f"variable-amplitude history `history` ({len(h.points_n)} turning points, "
          f"{h.per_approach} per approach, 1 Hz): {approaches} approaches, {points} turning "
          f"points, {time.perf_counter() - t0:.0f} s")  # fmt: skip
    print(f"  rainflow damage (m = {h.damage_exponent:g}) of the measured load against the "
          f"commanded history's: {err:+.2f} %; turning points' worst miss {max(worst_tp):.2f} % "
          f"of the {span:g} N range (median of the approaches' worst "
          f"{np.median(worst_tp):.2f} %)")  # fmt: skip
    print(f"goal: a variable-amplitude history of 10,000 turning points, rainflow damage "
          f"(m = 5) within 2 % of the commanded: {'met' if abs(err) <= 2.0 else 'MISSED'} "
          f"({err:+.2f} % over {points} turning points)")  # fmt: skip


def _rss_mb() -> float:
    """This process's resident memory now (MB)."""
    pages = int(Path("/proc/self/statm").read_text().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def in_contact(segments: int, per_segment: int, frequency_hz: float) -> None:
    """The bundled `in-contact` test, ``segments`` segments of ``per_segment`` load cycles
    at ``frequency_hz``, run through a real run folder: interrupted after 10, 100 and all
    but one segment and resumed each time; the resident memory and the resume's time at
    each (the run's, before the resume), the run folder but its traces on disk."""
    from fatigue_bench.campaign.session import new_run, resume_run

    prof = apply_checked(load_checked("in-contact"), {
        "campaign.cycles": segments, "references.force.waveform.cycles": per_segment,
        "references.force.waveform.frequency_hz": frequency_hz,
        "campaign.trace_schedule": "none"}, "benchmark")  # fmt: skip
    stops = [k for k in (10, 100, 1000, segments - 1) if k < segments]
    folder = Path(tempfile.mkdtemp(prefix="in-contact-")) / "run"
    print(f"in contact: {segments} segments of {per_segment} load cycles at {frequency_hz:g} "
          f"Hz ({segments * per_segment:.3g} load cycles), interrupted and resumed after "
          f"{', '.join(map(str, stops))}")  # fmt: skip
    print(f"  {'segments':>8}  {'resident (MB)':>13}  {'resume (s)':>10}  {'journal (MB)':>12}  "
          f"{'wall (s)':>8}")  # fmt: skip
    t0 = time.perf_counter()
    sessions = [new_run(prof, SimulatedBench, out=folder)]
    rows = []
    done = {"cycles": 0}

    def count(progress) -> None:
        done["cycles"] = progress.done

    for stop in [*stops, segments]:
        outcome = sessions[0].run(lambda stop=stop: done["cycles"] >= stop, count)
        # the journal, its parts, the table, the summary: all but the traces (the worst
        # cycle's, a segment long)
        journal = sum(f.stat().st_size for f in folder.rglob("*") if f.is_file()
                      and "traces" not in f.relative_to(folder).parts) / 2**20  # fmt: skip
        resident = _rss_mb()  # the run's, before the resume builds its own controller
        if stop == segments:
            rows.append((stop, resident, float("nan"), journal))
            break
        sessions.clear()  # the last session goes before the next is built
        gc.collect()
        t1 = time.perf_counter()
        sessions.append(resume_run(folder, lambda p: load_checked(str(p)),
                                   lambda _: SimulatedBench))  # fmt: skip
        rows.append((stop, resident, time.perf_counter() - t1, journal))
        print(f"  {stop:>8}  {rows[-1][1]:>13.0f}  {rows[-1][2]:>10.3f}  {journal:>12.1f}  "
              f"{time.perf_counter() - t0:>8.0f}")  # fmt: skip
    print(f"  {segments:>8}  {rows[-1][1]:>13.0f}  {'-':>10}  {rows[-1][3]:>12.1f}  "
          f"{time.perf_counter() - t0:>8.0f}  ({outcome.status}: "
          f"{outcome.reason or 'every cycle passed'})")  # fmt: skip
    resumes = [r[2] for r in rows[:-1]]
    grown = rows[-1][1] - rows[0][1]
    print(f"goal: {segments * per_segment:.3g} load cycles in contact, the journal flat in memory "
          f"and resume time: resident memory {rows[0][1]:.0f} -> {rows[-1][1]:.0f} MB "
          f"({grown:+.0f} MB), resumes {min(resumes):.2f}-{max(resumes):.2f} s")  # fmt: skip


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fatigue_bench", *args], cwd=ROOT,
                          capture_output=True, text=True)  # fmt: skip


def miner() -> None:
    """Miner's sum at failure: `ageing-specimen` run to its failure, and the specimens of
    `studies/sn-curve.yaml` that failed (each against the stated curve)."""
    import pandas as pd

    out = Path(tempfile.mkdtemp(prefix="miner-"))
    r = _cli("run", "ageing-specimen", "--no-report", "--quiet", "--out", str(out / "run"))
    rows = pd.read_parquet(out / "run" / "cycles.parquet")
    failed = "specimen failed" in r.stdout
    one = float(rows.miner_damage.iloc[-1])
    print(f"Miner's sum at failure against the stated curve: `ageing-specimen` "
          f"{one:.3f} at cycle {len(rows)} ({'failed' if failed else 'did NOT fail'}; exit "
          f"{r.returncode})")  # fmt: skip
    r = _cli("sweep", "--study", "studies/sn-curve.yaml", "--quiet", "--out", str(out / "sn"))
    study = json.loads((out / "sn" / "sn-study.json").read_text())
    sums = np.array([x["miner_sum"] for x in study["specimens"] if x["failed"]], dtype=float)
    beyond = sums[(sums < 0.7) | (sums > 1.3)]
    said = [ln.strip() for ln in r.stdout.splitlines() if "Miner's sum" in ln]
    print(f"  the S-N study: median {np.median(sums):.3f}, {sums.min():.3f} to {sums.max():.3f} "
          f"over {sums.size} failures, {beyond.size} beyond 0.7-1.3 "
          f"({', '.join(f'{v:.3f}' for v in beyond) or 'none'}); its report says: "
          f"{said[0] if said else '(nothing)'}")  # fmt: skip
    inside = failed and 0.7 <= one <= 1.3 and beyond.size == 0
    print("goal: Miner's sum at failure in `ageing-specimen` and the S-N study between 0.7 "
          "and 1.3, or the report says why not: "
          + ("met" if inside else "met: the report says why" if said and "spread" in said[0]
             else "MISSED"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=60, help="load cycles at each frequency")
    ap.add_argument("--long", type=int, default=0, help="load cycles at the best frequency")
    ap.add_argument("--blocks", type=int, default=10, help="approaches of the block programme")
    ap.add_argument("--block-hz", type=float, nargs="+", default=[0.5, 0.75, 1.0, 2.0],
                    help="the block programme's frequencies")  # fmt: skip
    ap.add_argument("--history", type=int, default=500, help="approaches of the history")
    ap.add_argument("--contact", type=int, nargs=3, default=[1000, 1000, 4.0],
                    metavar=("SEGMENTS", "PER_SEGMENT", "HZ"),
                    help="a test in contact (0 0 0: skip it)")  # fmt: skip
    ap.add_argument("--stiction", type=float, nargs="*", default=[],
                    help="static frictions (N) of plants to run 3000 load cycles at 1 Hz on")
    ap.add_argument("--no-miner", action="store_true",
                    help="skip Miner's sum at failure (ageing-specimen and the S-N study)")
    args = ap.parse_args()
    if not args.no_miner:
        miner()
    if args.stiction:
        stiction(1.0, 3000, args.stiction)
    if args.contact[0]:
        in_contact(int(args.contact[0]), int(args.contact[1]), float(args.contact[2]))
    if args.history:
        history(args.history)
    if args.blocks:
        blocks(args.blocks, args.block_hz)
    if not args.cycles:
        return
    best = sweep(args.cycles)
    print(f"goal: within 1 % after at most {SETTLE_GOAL} load cycles of compensation: "
          + (f"holds up to {best:g} Hz on this card" if best else "held at no frequency"))
    if args.long and best:
        long_run(args.long, [f for f in FREQUENCIES if f <= best][::-1])


def long_run(load_cycles: int, frequencies: list[float]) -> None:
    """``load_cycles`` at each of ``frequencies`` (the highest first) until one holds them
    all within 1 %: the highest frequency at which the sine goal holds."""
    held = None
    for f in frequencies:
        t0 = time.perf_counter()
        miss = misses(f, load_cycles, True)
        beyond = np.flatnonzero(miss[SETTLE_GOAL:] > TOLERANCE_PCT) + SETTLE_GOAL
        print(f"  {load_cycles} load cycles at {f:g} Hz: {beyond.size} beyond 1 % after the "
              f"first {SETTLE_GOAL} (worst {miss[SETTLE_GOAL:].max():.2f} %"
              + (f", at load cycles {', '.join(str(k + 1) for k in beyond[:12])}" if beyond.size
                 else "")
              + f"), the 99.9th percentile {np.percentile(miss, 99.9):.2f} %, median "
              f"{np.median(miss):.2f} %; {time.perf_counter() - t0:.0f} s")  # fmt: skip
        if beyond.size == 0:
            held = f
            break
    print(f"goal: {load_cycles} load cycles held within 1 % after at most {SETTLE_GOAL} of "
          "compensation: " + (f"met at {held:g} Hz, the highest of the frequencies tried that "
                              "holds it" if held else "MISSED at every frequency tried"))

if __name__ == "__main__":
    main()
