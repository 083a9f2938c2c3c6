"""The package as it was at an earlier commit, for a benchmark's baseline in the same run."""

from __future__ import annotations

import os
import subprocess
import tarfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def baseline_tree(tmp: Path, commit: str) -> Path:
    """``commit``'s tree, from ``git archive``, in ``tmp/baseline`` (run it with
    ``PYTHONPATH`` set to the folder returned)."""
    archive = tmp / "baseline.tar"
    subprocess.run(["git", "-C", str(ROOT), "archive", "-o", str(archive), commit], check=True)
    tree = tmp / "baseline"
    with tarfile.open(archive) as tar:
        tar.extractall(tree, filter="data")
    return tree


def tree_env(code: Path, cache: Path) -> dict:
    """The environment that runs the package in ``code`` with the compile cache ``cache``,
    and Python's bytecode cache on, as on a user's machine (a shell that turns it off
    would make every start compile the package's modules from source)."""
    env = {**os.environ, "PYTHONPATH": str(code), "NUMBA_CACHE_DIR": str(cache)}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env
