"""The plant's step compiled ahead, in a process of its own, while a first run starts.

On an empty compile cache a run spends most of its start compiling, one function after
the other on one core. The largest parts do not depend on one another: the plant's step
(``advance`` and everything it inlines, about 40 % of the compile) with the sensors and
the record, and the controller's design and step. ``python -m
fatigue_bench.sim.precompile`` compiles the first group into the cache for the
argument types the cycle kernel calls them with; when the kernel is compiled in the
run's own process, numba finds them in its cache (it looks there before compiling any
function) instead of compiling them a second time. ``aside.compile_aside`` starts it,
:func:`fatigue_bench.sim.kernel.join_aside` waits for it.
"""

from __future__ import annotations

from numba import float64, int64, types

from ..control.record import record_sample, record_truth
from ..plant.integrator import advance
from ..plant.sensors import measure

VECTOR = types.Array(float64, 1, "C")
#: the functions the cycle kernel calls besides the controller's step, with the argument
#: types it calls them with (``x, u, p, dt, substeps``; ``x, p, s, noise[k], meas``; ...)
ASIDE = (
    (advance, (VECTOR, float64, VECTOR, float64, int64)),
    (measure, (VECTOR, VECTOR, VECTOR, VECTOR, VECTOR)),
    (record_truth, (VECTOR, VECTOR, VECTOR)),
    (record_sample, (VECTOR, VECTOR, float64, VECTOR, VECTOR)),
)


def main() -> None:
    for function, args in ASIDE:
        function.compile(args)


if __name__ == "__main__":
    main()
