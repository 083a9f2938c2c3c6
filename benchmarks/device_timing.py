"""The C reference device in device-executed campaigns, beside a CPU-bound job.

    python benchmarks/device_timing.py [--cycles 1000] [--emulator-cycles 100] [--quiet-machine]

Builds ``device/`` with the system's ``cc`` (``-O2``), serves the simulated plant of
``tests/data/link-smoke.yaml`` to it (``fatigue-bench emulate --serve-plant``) and runs
``fatigue-bench run ... --plant udp://...?executes=device --cycles N`` through it, with a
CPU-bound process on each core beside it (the machine's two cores shared by the host, the
device, the plant and the load). Then the same campaign, for fewer cycles, through the
Python emulator (``fatigue-bench emulate --listen``), in the same run and beside the same
load. Prints, for each device, the cycles completed and lost, the late commands (the
device's overruns: a command applied later than 0.8 T after its sample) in all and in the
worst cycle, and the device's period jitter p99 (median and worst cycle) and maximum,
then the goals (issue 29): 0 late commands and 0 lost cycles through the C device.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from fatigue_bench.device import build  # noqa: E402

PROFILE = ROOT / "tests" / "data" / "link-smoke.yaml"
CLI = [sys.executable, "-m", "fatigue_bench"]


def _start(cmd: list[str], first: str) -> tuple[subprocess.Popen, str]:
    """A process, once its first line says ``first``; that line."""
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    line = proc.stdout.readline()
    if not line.startswith(first):
        raise SystemExit(f"{' '.join(cmd)}: {line}{proc.stderr.read()}")
    return proc, line.strip()


def campaign(url: str, cycles: int, out: Path) -> tuple[pd.DataFrame, int, float]:
    """The campaign through ``url``; its cycle rows, exit code and wall time."""
    t0 = time.time()
    r = subprocess.run([*CLI, "run", str(PROFILE), "--cycles", str(cycles), "--plant", url,
                        "--out", str(out), "--no-report", "--quiet"], cwd=ROOT,
                       capture_output=True, text=True)  # fmt: skip
    rows = out / "cycles.parquet"
    df = pd.read_parquet(rows) if rows.exists() else pd.DataFrame()
    return df, r.returncode, time.time() - t0


def through_c_device(tmp: Path, cycles: int) -> tuple[pd.DataFrame, int, float, str]:
    exe = build.build("fbdevice")
    sock = tmp / "plant.sock"
    plant, _ = _start([*CLI, "emulate", str(PROFILE), "--serve-plant", str(sock)], "serving")
    dev, line = _start([str(exe), "--plant", str(sock), "--listen", "127.0.0.1:0",
                        "--watchdog-periods", "500"], "listening on")  # fmt: skip
    realtime = dev.stdout.readline().strip()
    try:
        url = f"udp://{line.rsplit(' ', 1)[1]}?executes=device"
        df, rc, wall = campaign(url, cycles, tmp / "c-device")
    finally:
        dev.terminate()
        dev.communicate(timeout=30)
        plant.terminate()
        plant.communicate(timeout=30)
    return df, rc, wall, realtime


def through_emulator(tmp: Path, cycles: int) -> tuple[pd.DataFrame, int, float, str]:
    emu, line = _start([*CLI, "emulate", str(PROFILE), "--listen", "127.0.0.1:0",
                        "--watchdog-periods", "500"], "listening on")  # fmt: skip
    realtime = emu.stdout.readline().strip()
    try:
        url = f"udp://{line.rsplit(' ', 1)[1]}?executes=device"
        df, rc, wall = campaign(url, cycles, tmp / "emulator")
    finally:
        emu.terminate()
        emu.communicate(timeout=30)
    return df, rc, wall, realtime


def line(name: str, df: pd.DataFrame, asked: int, rc: int, wall: float) -> dict:
    if df.empty:
        print(f"{name:<16} no cycle completed (exit {rc})")
        return {"cycles": 0, "lost": asked, "late": float("nan")}
    done = len(df)
    out = {"cycles": done, "lost": asked - done, "late": int(df.late_commands.sum()),
           "late_worst": int(df.late_commands.max()), "lost_frames": int(df.lost_frames.sum()),
           "p99_med": df.jitter_p99_us.median(), "p99_worst": df.jitter_p99_us.max(),
           "max": df.jitter_max_us.max()}  # fmt: skip
    print(
        f"{name:<16} {done:5d}/{asked:<5d} exit {rc}  lost cycles {out['lost']:3d}  "
        f"late {out['late']:4d} (worst cycle {out['late_worst']})  lost frames "
        f"{out['lost_frames']:3d}  jitter p99 {out['p99_med']:5.0f} us median, "
        f"{out['p99_worst']:5.0f} us worst cycle; max {out['max']:6.0f} us  "
        f"({wall / 60:.1f} min)"
    )
    return out


def main() -> int:
    a = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    a.add_argument("--cycles", type=int, default=1000)
    a.add_argument("--emulator-cycles", type=int, default=100)
    a.add_argument("--quiet-machine", action="store_true")
    o = a.parse_args()
    why = build.unavailable()
    if why:
        raise SystemExit(why)
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        burners = [] if o.quiet_machine else [
            subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(os.cpu_count() or 2)]  # fmt: skip
        try:
            c = through_c_device(tmp, o.cycles)
            e = through_emulator(tmp, o.emulator_cycles)
            load = os.getloadavg()[0]
        finally:
            for b in burners:
                b.kill()
    beside = "a quiet machine" if o.quiet_machine else f"{len(burners)} CPU-bound processes"
    print(
        f"device-executed campaigns of {PROFILE.name} (5400 samples a cycle at 1 kHz), "
        f"beside {beside}; load average {load:.1f} on {os.cpu_count()} cores"
    )
    print(f"C device: {c[3]}; Python emulator: {e[3]}")
    got = line("C device", c[0], o.cycles, c[1], c[2])
    ref = line("Python emulator", e[0], o.emulator_cycles, e[1], e[2])
    print("  (the emulator counts no overruns of its own: its plant runs in its own time; "
          "the C device counts a command applied later than 0.8 T after its sample)")
    if ref.get("p99_med") and got.get("p99_med"):
        print(
            f"C device / emulator: jitter p99 x{got['p99_med'] / ref['p99_med']:.2f} (medians), "
            f"max x{got['max'] / ref['max']:.2f}"
        )
    ok = got["cycles"] == o.cycles and got["late"] == 0 and got["lost"] == 0
    print(
        f"goal: {o.cycles} cycles through the C device, 0 late commands and 0 lost cycles: "
        f"{'MET' if ok else 'MISSED'} ({got['late']} late, {got['lost']} lost)"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
