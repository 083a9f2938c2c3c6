"""The campaign runner: cycles, per-cycle statistics, run folders."""
