"""fatigue-bench: fatigue-test campaigns on electropneumatic benches.

Hybrid position/force control after Brun, Thomasset and Scavarda, on a
simulated bench or a real one.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("fatigue-bench")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+source"
