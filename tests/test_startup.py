"""A tool that starts at once: ``--help``, ``validate`` and ``show`` load neither numba,
scipy, pandas nor matplotlib, nor the compiled plant or kernel (how fast they start is
measured in benchmarks/startup.py, never here)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("numba", "scipy", "pandas", "matplotlib", "dask", "pyarrow")
COMPILED = ("fatigue_bench.plant.model", "fatigue_bench.plant.integrator",
            "fatigue_bench.sim.kernel", "fatigue_bench.control.step")  # fmt: skip

PROBE = """
import json, sys
from fatigue_bench.cli.app import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
print(json.dumps(sorted(sys.modules)), file=sys.stderr)
"""


@pytest.mark.parametrize("args", [["--help"], ["run", "--help"], ["validate", "smoke"],
                                  ["show", "smoke"]], ids=" ".join)  # fmt: skip
def test_the_quick_commands_load_nothing_heavy(args):
    r = subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True,
                       timeout=120)  # fmt: skip
    loaded = set(json.loads(r.stderr.strip().splitlines()[-1]))
    assert not {m for m in loaded if m.split(".")[0] in HEAVY}, args
    assert not loaded & set(COMPILED), args
    if args == ["--help"]:  # (a command's help: typer itself looks for pydantic types)
        assert "pydantic" not in loaded  # no profile is read to print the help


FIRST_CYCLE = """
import json, sys
import fatigue_bench
fatigue_bench.configure_cache()
from fatigue_bench.campaign import loop
seen = []
run_cycle = loop.CycleLoop.run_cycle


def spy(self, n):
    if not seen:  # what the run loaded before its first cycle
        seen.append(sorted(sys.modules))
    return run_cycle(self, n)


loop.CycleLoop.run_cycle = spy
from fatigue_bench.cli.app import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
print(json.dumps(seen[0]), file=sys.stderr)
print(json.dumps(sorted(sys.modules)), file=sys.stderr)
"""


@pytest.mark.parametrize("profile", ["smoke", "sine"])
def test_a_run_reaches_its_first_cycle_without_pandas_or_pyarrow(profile, tmp_path):
    """The tables and traces are written after a cycle: pyarrow is imported then, and
    pandas not at all by a run without its report (pyarrow would import it for its
    arrays and its dataset reader: the store builds and reads tables from buffers)."""
    r = subprocess.run([sys.executable, "-c", FIRST_CYCLE, "run", profile, "--cycles", "1",
                        "--no-report", "--quiet", "--out", str(tmp_path / "run")],
                       capture_output=True, text=True, timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    first, end = (json.loads(line) for line in r.stderr.strip().splitlines()[-2:])
    loaded = {m.split(".")[0] for m in first}
    assert not loaded & {"pandas", "pyarrow", "matplotlib", "dask"}, loaded
    assert "pyarrow" in end and not {m.split(".")[0] for m in end} & {"pandas", "matplotlib"}
