"""Fatigue science on the measured load: cycle counting, damage sums, S-N curves.

Pure functions and small stateful counters over numbers, no files and no bench: the
campaign feeds them each cycle's recorded load, the sweep report the specimens' lives.
"""
