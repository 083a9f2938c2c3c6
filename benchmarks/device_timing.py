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

Beside the C device's campaign, over the same minutes, ``benchmarks/stall_probe.c`` runs at
the device's priority with nothing to do but 20 us of work a period: its stalls of more
than 0.8 T are the machine's own floor under the device's late commands (a virtual
machine's hypervisor takes its vCPUs away now and then; /proc/stat's steal time is printed
too).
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


def _steal_s() -> float:
    """The CPU time the hypervisor has taken from this machine's vCPUs so far (s)."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


def start_probe(tmp: Path) -> subprocess.Popen:
    exe = tmp / "stall_probe"
    subprocess.run([build.compiler(), *build.FLAGS, "-o", str(exe),
                    str(ROOT / "benchmarks" / "stall_probe.c")], check=True)  # fmt: skip
    proc, _ = _start([str(exe)], "probing")
    return proc


def stop_probe(proc: subprocess.Popen) -> dict:
    """The probe's figures: periods, stalled, worst_us, woke_late, worst_wake_us."""
    proc.terminate()
    out, _ = proc.communicate(timeout=30)
    words = out.split()
    return {words[i]: float(words[i + 1]) for i in range(0, len(words) - 1, 2)}


def through_c_device(tmp: Path, cycles: int) -> tuple[pd.DataFrame, int, float, str, dict]:
    exe = build.build("fbdevice")
    sock = tmp / "plant.sock"
    plant, _ = _start([*CLI, "emulate", str(PROFILE), "--serve-plant", str(sock)], "serving")
    dev, line = _start([str(exe), "--plant", str(sock), "--listen", "127.0.0.1:0",
                        "--watchdog-periods", "500"], "listening on")  # fmt: skip
    realtime = dev.stdout.readline().strip()
    probe, steal = start_probe(tmp), _steal_s()
    try:
        url = f"udp://{line.rsplit(' ', 1)[1]}?executes=device"
        df, rc, wall = campaign(url, cycles, tmp / "c-device")
    finally:
        floor = stop_probe(probe)
        floor["steal_s"] = _steal_s() - steal
        dev.terminate()
        dev.communicate(timeout=30)
        plant.terminate()
        plant.communicate(timeout=30)
    return df, rc, wall, realtime, floor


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
           "late_worst": int(df.late_commands.max()),
           "late_cycles": int((df.late_commands > 0).sum()),
           "lost_frames": int(df.lost_frames.sum()),
           "p99_med": df.jitter_p99_us.median(), "p99_worst": df.jitter_p99_us.max(),
           "max": df.jitter_max_us.max()}  # fmt: skip
    print(
        f"{name:<16} {done:5d}/{asked:<5d} exit {rc}  lost cycles {out['lost']:3d}  "
        f"late {out['late']:4d} in {out['late_cycles']} cycles (worst cycle "
        f"{out['late_worst']})  lost frames "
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
    floor = c[4]
    periods = max(floor.get("periods", 0.0), 1.0)
    print(
        f"the machine's own floor over the same minutes (stall_probe.c at the device's "
        f"priority, 20 us of work a period): {floor.get('stalled', 0):.0f} of {periods:.0f} "
        f"periods stalled past 0.8 T ({1e6 * floor.get('stalled', 0) / periods:.1f} per "
        f"million; the C device: {1e6 * got['late'] / max(len(c[0]) * 5400, 1):.1f}), worst "
        f"{floor.get('worst_us', 0) / 1000:.2f} ms; woke past 0.8 T "
        f"{floor.get('woke_late', 0):.0f} times, worst {floor.get('worst_wake_us', 0) / 1000:.1f}"
        f" ms; the hypervisor's steal {floor['steal_s']:.1f} s of CPU"
    )
    ok = got["cycles"] == o.cycles and got["late"] == 0 and got["lost"] == 0
    print(
        f"goal: {o.cycles} cycles through the C device, 0 late commands and 0 lost cycles: "
        f"{'MET' if ok else 'MISSED'} ({got['late']} late, {got['lost']} lost)"
        + ("" if ok or not floor.get("stalled") else
           "; this machine stalls a bare real-time loop as often, so 0 cannot be had here")
    )
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
