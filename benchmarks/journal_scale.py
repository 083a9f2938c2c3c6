"""Does the journal cost the same after a thousand cycles and after ten million?

For each size N (1e3 ... 1e7) a synthetic run folder is built: N rows in parquet parts
of 1000 cycles and the journal's record of cycle N, as a real run leaves them. Then, in
a fresh process each: the resume (verifying the parts and the journal, restoring the
state) and 3000 appended cycles (three parts written), with the peak memory of that
process. The final table (cycles.parquet, written once at the end of a run) is linear by
nature; its time is printed too. The CSV mirror is left out here (ten million rows are
7 GB of text); its share of a resume is reading its last 64 KiB.

    python benchmarks/journal_scale.py            # 1e3 .. 1e7
    python benchmarks/journal_scale.py --quick    # 1e3 .. 1e5
    python benchmarks/journal_scale.py --durable  # as on a real bench: parts synced to disk
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import fatigue_bench  # noqa: E402

fatigue_bench.configure_cache()  # numba's cache of this tree, before numba loads
from fatigue_bench.campaign.state import HEAD  # noqa: E402
from fatigue_bench.control.layout import STATE  # noqa: E402
from fatigue_bench.store.journal import COLUMNS, Journal, JournalLayout, _table  # noqa: E402
from fatigue_bench.store.journal_records import pack  # noqa: E402

# the paper's benchmark: the controller's state; damage, a contact's peak, the plant's state
LAYOUT = JournalLayout(STATE.size, 8, HEAD)

CHILD = """
import json, resource, sys, time
import numpy as np
sys.path.insert(0, {root!r})
from fatigue_bench.campaign.state import HEAD
from fatigue_bench.store.journal import COLUMNS, Journal, JournalLayout
folder, n = sys.argv[1], int(sys.argv[2])
from pathlib import Path
t0 = time.perf_counter()
from fatigue_bench.control.layout import STATE
j = Journal(Path(folder), JournalLayout(STATE.size, 8, HEAD), csv=False, durable={durable})
rec = j.recover()
t_resume = time.perf_counter() - t0
assert rec.last.cycle == n, rec.last.cycle
row = np.ones(len(COLUMNS)); head = np.zeros(HEAD.size); c = np.zeros(STATE.size); b = np.zeros(8)
times = []
for k in range(n + 1, n + 3001):
    row[0] = k
    t = time.perf_counter()
    j.append(k, row, head, c, b)
    times.append(time.perf_counter() - t)
j.close()
times = np.array(times)
print(json.dumps({{
    "resume_s": t_resume,
    "append_median_us": float(np.median(times) * 1e6),
    "append_p99_us": float(np.percentile(times, 99) * 1e6),
    # the last part's write (the first one of a process also loads pyarrow's writer)
    "part_write_ms": float(times[-1] * 1e3),
    "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
}}))
"""


def build(folder: Path, n: int) -> float:
    """A run folder with ``n`` completed cycles (parts and the journal's record)."""
    parts = folder / "cycles.parts"
    parts.mkdir(parents=True)
    rng = np.random.default_rng(0)
    block = rng.standard_normal((LAYOUT.part_rows, len(COLUMNS)))
    t0 = time.perf_counter()
    for first in range(1, n + 1, LAYOUT.part_rows):
        last = min(first + LAYOUT.part_rows - 1, n)
        rows = block[: last - first + 1].copy()
        rows[:, 0] = np.arange(first, last + 1)
        pq.write_table(
            _table(rows), parts / f"part-{first:08d}-{last:08d}.parquet", compression="zstd"
        )
    row = np.ones(len(COLUMNS))
    row[0] = n
    record = pack(LAYOUT, n, row, np.zeros(HEAD.size), np.zeros(STATE.size), np.zeros(8))
    (folder / "journal.bin").write_bytes(record)
    return time.perf_counter() - t0


def final_table_s(folder: Path) -> float:
    j = Journal(folder, LAYOUT, csv=False)
    j.recover()
    t0 = time.perf_counter()
    j.write_table(folder / "cycles.parquet")
    j.close()
    return time.perf_counter() - t0


def main() -> None:
    quick = "--quick" in sys.argv
    durable = "--durable" in sys.argv
    sizes = [10**3, 10**4, 10**5] if quick else [10**3, 10**4, 10**5, 10**6, 10**7]
    print(
        f"journal of the paper's benchmark: {LAYOUT.record_bytes} bytes a record, parts of "
        f"{LAYOUT.part_rows} cycles"
    )
    print(
        f"{'cycles':>10} {'resume s':>9} {'append us':>10} {'p99 us':>8} {'part ms':>8} "
        f"{'peak MB':>8} {'final table s':>14}"
    )
    results = []
    for n in sizes:
        with tempfile.TemporaryDirectory(dir=ROOT / "reports") as tmp:
            folder = Path(tmp) / "run"
            build(folder, n)
            child = CHILD.format(root=str(ROOT), durable=durable)
            out = subprocess.run(
                [sys.executable, "-c", child, str(folder), str(n)],
                capture_output=True,
                text=True,
                check=True,
            )
            r = json.loads(out.stdout)
            r["final_s"] = final_table_s(folder)
            results.append((n, r))
            print(
                f"{n:>10} {r['resume_s']:9.4f} {r['append_median_us']:10.1f} "
                f"{r['append_p99_us']:8.1f} {r['part_write_ms']:8.1f} {r['rss_mb']:8.0f} "
                f"{r['final_s']:14.2f}"
            )
    (n0, a), (n1, b) = results[0], results[-1]
    print(
        f"from {n0} to {n1} cycles: resume x{b['resume_s'] / a['resume_s']:.2f}, append x"
        f"{b['append_median_us'] / a['append_median_us']:.2f}, peak memory x"
        f"{b['rss_mb'] / a['rss_mb']:.2f} (flat is x1); the final table x"
        f"{b['final_s'] / a['final_s']:.0f} (linear: it is written once, at the end)"
    )


if __name__ == "__main__":
    main()
