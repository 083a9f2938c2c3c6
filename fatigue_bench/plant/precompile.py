"""The plant's step compiled ahead, in a process of its own, while a first run starts.

On an empty compile cache a run spends most of its start compiling, one function after
the other on one core. The two largest parts do not depend on each other: the plant's
step (``advance`` and everything it inlines, about 40 % of the compile) and the
controller's design and step. ``python -m fatigue_bench.plant.precompile`` compiles the
plant's step into the cache for the argument types the cycle kernel calls it with; when
the kernel is compiled in the run's own process, numba finds the step in its cache
(it looks there before compiling any function) instead of compiling it a second time.
:mod:`fatigue_bench.campaign.kernel` starts it and waits for it.
"""

from __future__ import annotations

from numba import float64, int64, types

from .integrator import advance

#: ``advance(x, u, p, dt, substeps)`` as the cycle kernel calls it
ADVANCE_ARGS = (types.Array(float64, 1, "C"), float64, types.Array(float64, 1, "C"), float64, int64)


def main() -> None:
    advance.compile(ADVANCE_ARGS)


if __name__ == "__main__":
    main()
