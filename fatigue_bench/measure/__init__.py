"""Measuring a cycle: its statistics, pure functions of the recorded signals (what each
statistic means is in ``spec/statistics.py``, the catalogue)."""
