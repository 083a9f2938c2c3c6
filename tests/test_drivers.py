"""The driver tier: a lab's SampleIO, installed as a package, runs campaigns through the
one driver loop; a driver that raises or blocks leaves the bench safe, exit 3, data kept.

The driver is docs/drivers.md's worked example, taken from the page itself: it reads the
simulated plant that ``emulate --serve-plant`` serves, using nothing of fatigue-bench."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import pandas as pd
import pytest

from .support.c_device import served_plant
from .support.cli import cli

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
LINK = str(ROOT / "tests" / "data" / "link-quick.yaml")

FAULTY = '''
import time
from .daq import PlantSocketDAQ


class Faulty(PlantSocketDAQ):
    """The example driver, broken after a number of reads: "raise:N:PATH" or "block:N:PATH"."""

    def __init__(self, argument):
        self.how, n, path = argument.split(":", 2)
        super().__init__(path)
        self.left = int(n)

    def read(self):
        self.left -= 1
        if self.left == 0 and self.how == "raise":
            raise OSError("the card stopped answering")
        if self.left == 0 and self.how == "block":
            time.sleep(0.5)
        return super().read()
'''


def _example() -> str:
    text = (ROOT / "docs" / "drivers.md").read_text()
    return re.search(r"```python\n(.*?)```", text, re.S).group(1)


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """docs/drivers.md's driver, installed as a lab's package would be."""
    root = tmp_path_factory.mktemp("site")
    pkg = root / "labdaq"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "daq.py").write_text(_example())
    (pkg / "faulty.py").write_text(FAULTY)
    info = root / "labdaq-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: labdaq\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[fatigue_bench.drivers]\nplantdaq = labdaq.daq:PlantSocketDAQ\n"
        "faulty = labdaq.faulty:Faulty\n"
    )
    return root


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    """The simulated plant, served to one run after another (each homes the bench first)."""
    with served_plant(tmp_path_factory, LINK) as (path, _):
        yield path


def test_the_example_driver_uses_nothing_of_the_package():
    code = _example()
    assert "fatigue_bench" not in code and "import socket" in code


def test_a_campaign_runs_through_the_example_driver(site, plant, tmp_path):
    env = {"PYTHONPATH": str(site)}
    out = tmp_path / "drv"
    r = cli("run", LINK, "--cycles", "2", "--plant", f"plantdaq:{plant}", "--out", str(out),
            "--no-report", env=env)  # fmt: skip
    assert r.returncode in (0, 1), r.stdout + r.stderr
    off = cli("run", LINK, "--cycles", "2", "--out", str(tmp_path / "off"), "--no-report")
    rt = pd.read_parquet(out / "cycles.parquet")
    sim = pd.read_parquet(tmp_path / "off" / "cycles.parquet")
    assert len(rt) == len(sim) == 2, off.stderr
    for col, tol in (("pos_mae_mm", 0.15), ("force_mae_n", 0.2), ("pos_max_err_mm", 0.15)):
        rel = (rt[col] - sim[col]).abs() / sim[col]
        assert (rel < tol).all(), (col, rt[col].tolist(), sim[col].tolist())
    assert rt.jitter_p99_us.notna().all() and rt.late_commands.notna().all()
    man = json.loads((out / "manifest.json").read_text())
    assert man["plant"] == f"plantdaq:{plant}" and man["completed_cycles"] == 2
    homing = man["sessions"][0]["homing"]
    assert homing["duration_s"] > 0


@pytest.mark.parametrize(
    ("how", "said"),
    [
        ("raise", "raised OSError: the card stopped"),
        ("block", "blocked in a call for more than 0.2 s"),
    ],
)
def test_a_driver_that_raises_or_blocks_ends_the_run_safe_with_the_data_kept(
    site, plant, tmp_path, how, said
):
    env = {"PYTHONPATH": str(site)}
    out = tmp_path / "run"
    # the homing move and one cycle (3,500 samples) pass; the second or third breaks
    r = cli("run", LINK, "--cycles", "3", "--plant", f"faulty:{how}:9000:{plant}", "--out",
            str(out), "--no-report", env=env)  # fmt: skip
    assert r.returncode == 3, r.stdout + r.stderr
    assert said in r.stdout + r.stderr and "Traceback" not in r.stderr
    assert "--resume" in r.stdout + r.stderr
    assert len(pd.read_parquet(out / "cycles.parquet")) >= 1


def test_an_unknown_driver_is_a_clear_error(site, tmp_path):
    r = cli("run", LINK, "--plant", "nosuchdaq:x", "--out", str(tmp_path / "x"),
            env={"PYTHONPATH": str(site)})  # fmt: skip
    assert r.returncode == 2 and "fatigue_bench.drivers" in r.stderr and "plantdaq" in r.stderr


def test_a_driver_bench_holds_in_its_safe_state_and_is_homed_again(site, plant, tmp_path, capsys):
    """Issue 32, pause and hold on the driver tier: the driver's safe state while held,
    then homing, then the campaign goes on in the same session."""
    from .support.cli import start
    from .test_hold import _hold_a_while, _pauses

    out = tmp_path / "held"
    run = start("run", LINK, "--cycles", "2", "--plant", f"plantdaq:{plant}", "--out", str(out),
                "--no-report", "--quiet", "--set", "campaign.hold=safe-state",
                env={"PYTHONPATH": str(site)})  # fmt: skip
    try:
        deadline = time.time() + 120
        while not (out / "manifest.json").exists() and time.time() < deadline:
            time.sleep(0.05)
        _hold_a_while(out, run, 1.0, capsys)
        run.communicate(timeout=180)
    finally:  # however the test ends, no run is left behind for a later test to meet
        if run.poll() is None:
            run.kill()
        run.communicate(timeout=60)
    assert run.returncode in (0, 1)
    (p,) = _pauses(out)
    assert p["mode"] == "safe-state" and "homing" in p and "refused" not in p
    assert json.loads((out / "manifest.json").read_text())["completed_cycles"] == 2
