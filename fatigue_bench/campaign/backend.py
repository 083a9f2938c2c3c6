"""The contract between the campaign runner and a bench, and the plug-in point for a lab's own.

The runner owns the campaign: it makes the :class:`~fatigue_bench.control.controller.Controller`,
measures every cycle from its recorded signals, judges it, detects a specimen's failure,
applies learning and writes the run folder, the same way for every bench. A backend
only executes cycles on its bench. The built-in ones are
:class:`~fatigue_bench.sim.simulated.SimulatedBench` and
:class:`~fatigue_bench.link.host.LinkedBench`. A lab adds its own (an NI-DAQmx card, an
EtherCAT drive, an FMU co-simulation) as a Python package that declares an entry point
in the group ``fatigue_bench.plants``::

    [project.entry-points."fatigue_bench.plants"]
    mydaq = "mylab.fatigue:make_bench"

where ``make_bench(profile, argument)`` returns a :class:`BenchBackend` (subclassing
:class:`Bench` gives the optional parts their defaults); ``fatigue-bench run PROFILE
--plant mydaq:ARGUMENT`` then uses it (``ARGUMENT`` is the text after the colon).
"""

from __future__ import annotations

from importlib.metadata import entry_points
from typing import Protocol, runtime_checkable

import numpy as np

from ..control.controller import Controller
from ..profile.errors import InputError

GROUP = "fatigue_bench.plants"


class BenchStop(RuntimeError):
    """The bench had to stop in the middle of a cycle (a safety limit, a lost link, a fault).

    ``samples`` is how many samples of the cycle's record were run: the runner keeps them
    as the cycle's partial trace. The message says why; the runner keeps every completed
    cycle and marks the run aborted with it.
    """

    def __init__(self, message: str, samples: int = 0):
        super().__init__(message)
        self.samples = samples


class HoldRefused(RuntimeError):
    """The bench cannot hold as ``campaign.hold`` asks: the run goes on, and says why."""


class BenchUnavailable(RuntimeError):
    """No bench answers: nothing has been written, and the run does not start."""


@runtime_checkable
class BenchBackend(Protocol):
    """What the runner needs from a bench, in the order it uses it.

    * ``kind``: ``simulated``, ``udp`` or a plug-in's name (a run resumes on the same kind).
    * ``knows_truth``: True when the record's true-signal columns are filled (a simulation);
      a real bench leaves them NaN and the runner measures on the sensed signals.
    * ``warm_up()``: start what the first cycle will need, as soon as the bench is made and
      before the controller is designed (the simulated bench compiles its plant's step on
      another core on an empty compile cache).
    * ``connect(controller)``: reach the bench before anything is written (and keep it
      under ``controller`` from then on); raise :class:`BenchUnavailable` when nothing
      answers.
    * ``home(controller)``: bring the bench to the cycle's start before the first cycle of a
      session; returns what it did (stored in the manifest) or None.
    * ``run_cycle(cycle, controller, record)``: execute cycle ``cycle``: every sample, sense,
      ``controller_step`` with the controller's arrays, actuate; fill ``record`` (shape
      ``(n, REC.size)``: :func:`~fatigue_bench.control.record.record_sample` for every row,
      the truth columns too when ``knows_truth``). Returns the statistics only the bench
      knows (the ``bench`` columns of the catalogue: the simulated specimen's damage, the
      link's timing); the runner sets the others NaN. Raises :class:`BenchStop` when the
      bench must stop.
    * ``snapshot()`` / ``restore(vector)`` / ``snapshot_size``: what a later cycle depends on
      besides the controller (the simulated plant's state), a float vector of fixed size.
    * ``close()``: put the bench in its safe state and release it (always called).

    Optional: ``session_notes``, a dict of what the session was given (a link's real-time
    scheduling, say), stored with the session in the run's manifest after homing; and
    ``hold(controller, mode, released)``: hold the bench ``under-control`` or in its
    ``safe-state`` until ``released()`` (``fatigue-bench pause``); a dict of what it did,
    or :class:`HoldRefused`. A bench without it is not held: the run goes on, says so.
    """

    kind: str
    knows_truth: bool

    def warm_up(self) -> None: ...

    def connect(self, controller: Controller) -> None: ...

    def home(self, controller: Controller) -> dict | None: ...

    def run_cycle(self, cycle: int, controller: Controller, record: np.ndarray) -> dict: ...

    def snapshot(self) -> np.ndarray: ...

    def restore(self, snap: np.ndarray) -> None: ...

    @property
    def snapshot_size(self) -> int: ...

    def close(self) -> None: ...


class Bench:
    """Defaults for the optional parts of :class:`BenchBackend`: nothing to warm up,
    connect, home, carry over or close."""

    kind = "plug-in"
    knows_truth = False

    def warm_up(self) -> None:
        return None

    def connect(self, controller: Controller) -> None:
        return None

    def home(self, controller: Controller) -> dict | None:
        return None

    def snapshot(self) -> np.ndarray:
        return np.zeros(0)

    def restore(self, snap: np.ndarray) -> None:
        return None

    @property
    def snapshot_size(self) -> int:
        return 0

    def close(self) -> None:
        return None


def installed_plants() -> list[str]:
    """The names of the installed bench plug-ins."""
    return sorted(ep.name for ep in entry_points(group=GROUP))


def plugin_factory(name: str, argument: str):
    """``profile -> bench`` for the plug-in ``name`` (InputError if there is none)."""
    found = {ep.name: ep for ep in entry_points(group=GROUP)}
    if name not in found:
        known = ", ".join(sorted(found)) or "none installed"
        raise InputError.single(
            "--plant",
            f"'{name}' is not simulated, udp://HOST:PORT or an "
            f"installed bench plug-in (entry points '{GROUP}': {known})",
        )
    make = found[name].load()
    return lambda profile: make(profile, argument)
