"""Running the ``fatigue-bench`` command from tests, as a user would: in a subprocess."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ENV = {**os.environ, "COLUMNS": "100"}


def cli(*args, env: dict | None = None, **kw) -> subprocess.CompletedProcess:
    """``fatigue-bench ARGS`` to its end, its output captured as text; ``env`` adds
    variables to the environment."""
    kw.setdefault("timeout", 600)
    return subprocess.run(
        [sys.executable, "-m", "fatigue_bench", *args],
        capture_output=True,
        text=True,
        env={**ENV, **(env or {})},
        **kw,
    )


def _as_at_a_terminal() -> None:
    """Ctrl-C (SIGINT) at its default in the child, as in a terminal: a shell that
    started the tests in the background (``pytest &``, a script run with ``&``) has them
    ignore it, and the child would inherit that."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start(*args, env: dict | None = None) -> subprocess.Popen:
    """``fatigue-bench ARGS`` in the background, its output captured as text; Ctrl-C
    reaches it as at a terminal, however the tests were started."""
    return subprocess.Popen(
        [sys.executable, "-m", "fatigue_bench", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**ENV, **(env or {})},
        preexec_fn=_as_at_a_terminal,
    )


def wait_rows(csv: Path, rows: int, proc: subprocess.Popen, timeout: float = 120) -> None:
    """Until the run journalling into ``csv`` has written more than ``rows`` lines."""
    t0 = time.time()
    while time.time() - t0 < timeout:
        if csv.exists() and len(csv.read_text().splitlines()) > rows:
            return
        if proc.poll() is not None:
            pytest.fail(f"run ended before {rows} cycles: {proc.stderr.read()}")
        time.sleep(0.02)
    pytest.fail("timed out waiting for cycles")
