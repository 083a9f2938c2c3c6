"""A first run on an empty compile cache compiles the plant's step in a child process while
it compiles the rest (``sim/kernel.py``, ``sim/precompile.py``): the kernel then
loads the step from the cache, the records are the same, and a child that fails or hangs
costs nothing but the time it would have saved."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import fatigue_bench.children as children
import fatigue_bench.sim.aside as aside
import fatigue_bench.sim.kernel as kernel
from fatigue_bench.campaign.inputs import load_checked
from fatigue_bench.campaign.loop import CycleLoop
from fatigue_bench.plant.sensors import noise_generator
from fatigue_bench.sim.simulated import SimulatedBench

COLD = """
import json, sys
import numpy as np
from numba.core import event
compiled = []
class Seen(event.Listener):
    def on_start(self, e): pass
    def on_end(self, e): compiled.append(e.data["dispatcher"].py_func.__qualname__)
event.register("numba:compile", Seen())
from fatigue_bench.campaign.inputs import load_checked
from fatigue_bench.campaign.loop import CycleLoop
from fatigue_bench.sim.simulated import SimulatedBench
prof = load_checked("smoke")
bench = SimulatedBench(prof)
bench.warm_up()  # the runner's first step: the plant's step compiles aside
loop = CycleLoop(prof, bench)
loop.run_cycle(1)
np.save(sys.argv[1], loop.record)
print(json.dumps(compiled))
"""


def _args(prof_name: str = "smoke"):
    prof = load_checked(prof_name)
    loop = CycleLoop(prof, SimulatedBench(prof))
    c, ref = loop.controller, loop.controller.reference
    rng = noise_generator(prof.campaign.seed, 1)
    rec = np.zeros_like(loop.record)
    x = loop.bench.x.copy()
    return (x, c.st.copy(), loop.bench._p, loop.bench._s, c.c, c.p_nom, c.refs, rng, ref.dt,
            prof.control.substeps, rec)  # fmt: skip


def _controller_arrays(args):
    """``st, c, p_nom, refs`` of the kernel's arguments, what :func:`join_aside` takes."""
    return args[1], args[4], args[5], args[6]


@pytest.mark.slow
def test_a_cold_compile_takes_the_plant_step_from_the_child(tmp_path, monkeypatch):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    r = subprocess.run([sys.executable, "-c", COLD, str(tmp_path / "cold.npy")], env=env,
                       capture_output=True, text=True, timeout=600)  # fmt: skip
    assert r.returncode == 0, r.stderr
    compiled = json.loads(r.stdout.strip().splitlines()[-1])
    # the kernel and the controller's step compiled here, the plant's step not: loaded
    assert "run_cycle" in compiled and "controller_step" in compiled
    assert "advance" not in compiled and "_locate" not in compiled
    import fatigue_bench._cache as cache

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    assert cache.is_warm()  # what a second run sees: no child started then
    prof = load_checked("smoke")
    loop = CycleLoop(prof, SimulatedBench(prof))  # this process: the warm cache
    loop.run_cycle(1)
    assert np.array_equal(np.load(tmp_path / "cold.npy"), loop.record)


def test_a_child_that_fails_or_hangs_costs_nothing(monkeypatch):
    args = _args()
    failed = subprocess.Popen([sys.executable, "-c", "raise SystemExit(3)"])
    monkeypatch.setitem(aside._ASIDE, "child", failed)
    kernel.join_aside(*_controller_arrays(args))
    assert failed.returncode == 3 and aside._ASIDE["child"] is None
    hung = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    monkeypatch.setitem(aside._ASIDE, "child", hung)
    monkeypatch.setattr(kernel, "ASIDE_TIMEOUT_S", 0.2)
    kernel.join_aside(*_controller_arrays(args))
    assert hung.poll() is not None  # killed, and waited for
    kernel.run_cycle(*args)  # the kernel runs all the same
    assert np.isfinite(args[-1]).all()


def test_a_child_only_on_an_empty_cache_and_never_in_a_worker(monkeypatch):
    started = []
    monkeypatch.setattr(subprocess, "Popen", lambda cmd, **kw: started.append(cmd) or 1)
    import atexit

    monkeypatch.setattr(atexit, "register", lambda *a: None)
    monkeypatch.setitem(aside._ASIDE, "child", None)
    monkeypatch.setattr(aside, "is_warm", lambda: True)
    aside.compile_aside()
    assert started == []
    monkeypatch.setattr(aside, "is_warm", lambda: False)
    import multiprocessing

    monkeypatch.setattr(multiprocessing, "parent_process", lambda: object())
    aside.compile_aside()
    assert started == []  # a sweep's worker
    monkeypatch.setattr(multiprocessing, "parent_process", lambda: None)
    monkeypatch.setattr(children.os, "sched_getaffinity", lambda _pid: {0}, raising=False)
    aside.compile_aside()
    assert started == []  # one core
    monkeypatch.setattr(children.os, "sched_getaffinity", lambda _pid: {0, 1}, raising=False)
    aside.compile_aside()
    assert started == [[sys.executable, "-m", "fatigue_bench.sim.precompile"]]
    assert aside.take_aside() == 1 and aside.take_aside() is None


@pytest.mark.slow
def test_the_package_sets_nothing_of_the_process_on_import():
    """Importing fatigue_bench leaves numba's cache (and everything else of the process)
    alone: a notebook's or a plug-in's numba code keeps its own; the command line and an
    explicit ``configure_cache()`` set it."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    probe = (
        "import os, fatigue_bench; a = os.environ.get('NUMBA_CACHE_DIR');"
        "fatigue_bench.configure_cache(); print(a, os.environ['NUMBA_CACHE_DIR'])"
    )
    r = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True,
                       timeout=60)  # fmt: skip
    assert r.returncode == 0, r.stderr
    before, after = r.stdout.split()
    assert before == "None" and "fatigue-bench" in after and "numba-" in after
