"""Where numba keeps the compiled hot loop, keyed by the package's own source.

numba's on-disk cache checks only the source file of the function it compiled,
not the files of the functions it inlined: after an edit (or an upgrade) of the
plant or the controller, the campaign kernel would load stale machine code. The
cache therefore lives in a folder named by a hash of the source files of the
sub-packages with compiled code, under the user's cache directory (never inside
site-packages, which may be read-only). A NUMBA_CACHE_DIR set by the user is left
alone.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


#: the sub-packages that hold compiled (numba) code or what it calls
COMPILED = ("plant", "control", "references", "campaign", "sim", "link", "emulator", "measure",
            "fatigue")


def source_hash() -> str:
    h = hashlib.sha256()
    for path in sorted(p for d in COMPILED for p in (_PACKAGE / d).rglob("*.py")):
        h.update(str(path.relative_to(_PACKAGE)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def configure() -> None:
    """Point numba's cache at the folder of this source tree. Called by the command line's
    entry point before numba is imported; a script or notebook that drives the package
    itself calls ``fatigue_bench.configure_cache()`` first (numba reads the setting when it
    is imported). A NUMBA_CACHE_DIR already set is left alone; nothing else of the process
    is touched."""
    if "NUMBA_CACHE_DIR" in os.environ:
        return
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    os.environ["NUMBA_CACHE_DIR"] = str(Path(base) / "fatigue-bench" / f"numba-{source_hash()}")


def is_warm() -> bool:
    """Whether the campaign's kernel has been compiled into the cache already (a first
    run compiles it, which takes a while)."""
    folder = Path(os.environ.get("NUMBA_CACHE_DIR", ""))
    return folder.is_dir() and any(folder.glob("sim_*/kernel.run_cycle-*.nbi"))


def dask_setup(worker=None) -> None:
    """A dask worker's preload (``dask worker ADDRESS --preload fatigue_bench._cache``):
    the cache of this source tree, before the worker imports numba."""
    configure()
