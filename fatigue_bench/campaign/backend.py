"""The contract of a bench backend, and the plug-in point for a lab's own.

A backend is what the campaign runner drives, one cycle at a time. The built-in
ones are :class:`~fatigue_bench.campaign.engine.SimulatedBench` and
:class:`~fatigue_bench.link.host.LinkedBench`. A lab adds its own (an NI-DAQmx
card, an EtherCAT drive, an FMU co-simulation) as a Python package that declares
an entry point in the group ``fatigue_bench.plants``::

    [project.entry-points."fatigue_bench.plants"]
    mydaq = "mylab.fatigue:make_bench"

where ``make_bench(profile, argument)`` returns an object with the attributes and
methods of :class:`BenchBackend`; ``fatigue-bench run PROFILE --plant mydaq:ARGUMENT``
then uses it (``ARGUMENT`` is the text after the colon, possibly empty).
"""

from __future__ import annotations

from importlib.metadata import entry_points
from typing import Protocol, runtime_checkable

import numpy as np

from ..plant.params import BenchParams
from ..profile.errors import InputError
from ..profile.schema import Profile
from ..references.cycle import CycleReference

GROUP = "fatigue_bench.plants"


@runtime_checkable
class BenchBackend(Protocol):
    """What the runner needs from a bench.

    * ``run_cycle()`` runs the next cycle and returns a ``CycleResult``: the cycle
      number, its statistics (:func:`~fatigue_bench.campaign.statistics.cycle_statistics`
      of the recorded signals) and the record, one row of ``REC_NAMES`` a sample.
      It raises an exception (any) when the bench must stop; the runner keeps
      every completed cycle and marks the run aborted with the exception's text.
    * ``snapshot()`` / ``restore(vector)`` / ``snapshot_size``: everything a later
      cycle depends on, as a float vector of fixed size, for resume.
    * ``close()`` (optional): put the bench in its safe state and release it.
    """

    profile: Profile
    bench: BenchParams
    reference: CycleReference
    next_cycle: int
    ages: bool
    learns: bool

    def run_cycle(self): ...

    def snapshot(self) -> np.ndarray: ...

    def restore(self, snap: np.ndarray) -> None: ...

    @property
    def snapshot_size(self) -> int: ...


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
