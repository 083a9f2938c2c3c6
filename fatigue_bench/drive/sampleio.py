"""The sample-level driver tier: a lab's DAQ driven from the host, one sample at a time.

Beside the whole-cycle contract (:class:`~fatigue_bench.campaign.backend.BenchBackend`),
a lab whose DAQ card is driven from the host writes only a :class:`SampleIO`: open it,
read the sensors, write the valve command, go to the safe state, close it. One loop
(:class:`~fatigue_bench.drive.loop.DriverBench`) runs every such driver: the period on an
absolute clock, the shared controller step, the safety limits, homing, the record, the
timing, a driver that raises or blocks. The driver needs nothing of ``link/`` or of the
simulator. It is declared as an entry point of the group ``fatigue_bench.drivers``::

    [project.entry-points."fatigue_bench.drivers"]
    mydaq = "mylab.daq:MyDaq"      # MyDaq(argument) -> SampleIO

and ``fatigue-bench run PROFILE --plant mydaq:Dev1`` runs it (docs/drivers.md has a
worked example).
"""

from __future__ import annotations

from collections.abc import Sequence
from importlib.metadata import entry_points
from typing import Protocol, runtime_checkable

GROUP = "fatigue_bench.drivers"
#: the status bit a driver reports when the supply pressure is low (the link's bit)
SUPPLY_LOW = 16


@runtime_checkable
class SampleIO(Protocol):
    """A bench's I/O, sample by sample. Every value in SI.

    * ``open(period_s)``: reach the hardware and get ready to be read every ``period_s``;
      raise an exception (its message says why) when it cannot.
    * ``read()``: the sensors now: ``(y_m, p_p_pa, p_n_pa, load_n)`` (position from
      mid-stroke, + towards the structure; absolute pressures; NaN load without a load
      cell) and the status bits the hardware reports itself (:data:`SUPPLY_LOW`, else 0).
      It must return well within the period.
    * ``write(u_v)``: apply the valve command (V, within +-u_max; the N valve gets -u)
      until the next write.
    * ``safe_state()``: both valves at 0 V now. It must not fail, and it may be called from
      another thread while ``read`` or ``write`` blocks.
    * ``close()``: release the hardware (after the safe state).
    """

    def open(self, period_s: float) -> None: ...

    def read(self) -> tuple[Sequence[float], int]: ...

    def write(self, u_v: float) -> None: ...

    def safe_state(self) -> None: ...

    def close(self) -> None: ...


def driver_factory(name: str):
    """``argument -> SampleIO`` of the installed driver ``name``, or None."""
    found = {ep.name: ep for ep in entry_points(group=GROUP)}
    return found[name].load() if name in found else None


def installed() -> list[str]:
    return sorted(ep.name for ep in entry_points(group=GROUP))
