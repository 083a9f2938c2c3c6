"""Every test points numba at the compile cache of this source tree first, as the command
line does at its start (the package itself never sets it on import)."""

import fatigue_bench

fatigue_bench.configure_cache()
