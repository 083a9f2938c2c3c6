"""fatigue-bench: fatigue-test campaigns on electropneumatic benches.

Hybrid position/force control after Brun, Thomasset and Scavarda, on a
simulated bench or a real one.
"""

from ._cache import configure as configure_cache  # noqa: F401  (the public way to set it)


def __getattr__(name: str):
    """``__version__``, read from the installed metadata on first use (not at start-up)."""
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("fatigue-bench")
        except PackageNotFoundError:  # a source tree that is not installed
            return "0.0.0+source"
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
