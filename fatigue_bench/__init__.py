"""fatigue-bench: fatigue-test campaigns on electropneumatic benches.

Hybrid position/force control after Brun, Thomasset and Scavarda, on a
simulated bench or a real one.
"""

from importlib.metadata import PackageNotFoundError, version

from ._cache import configure as _configure_cache

_configure_cache()  # before numba is imported anywhere in the package

try:
    __version__ = version("fatigue-bench")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+source"
