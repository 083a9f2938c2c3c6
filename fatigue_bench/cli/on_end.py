"""``run --on-end CMD``: a lab's own command (a mail, a chat message) when a run ends.

The command runs through the shell, with the run's end in its environment; its output
goes where the run's goes. It cannot change the run's exit code, nor hold the terminal
for long: it is stopped after :data:`TIMEOUT_S`.
"""

from __future__ import annotations

import os
import subprocess

from ..campaign.finish import RunOutcome
from .app import err_console

#: how long the command may take before it is stopped (s)
TIMEOUT_S = 120.0
PREFIX = "FATIGUE_BENCH_"


def end_environment(outcome: RunOutcome, profile: str, code: int) -> dict[str, str]:
    """What the command is told, as ``FATIGUE_BENCH_*`` variables."""
    failed = [name for name, lim in outcome.verdict.get("limits", {}).items()
              if lim.get("failing_cycles")]  # fmt: skip
    words = {
        "completed": "every cycle passed",
        "failed-acceptance": f"failed acceptance on {', '.join(failed)}",
    }.get(outcome.status, outcome.status)
    told = {
        "STATUS": outcome.status,
        "EXIT_CODE": str(code),
        "RUN_DIR": str(outcome.folder),
        "PROFILE": profile,
        "CYCLES_DONE": str(outcome.completed),
        "CYCLES_PLANNED": str(outcome.planned),
        "FAILED_LIMITS": ",".join(failed),
        "REASON": outcome.reason,
        "SUMMARY": f"{profile}: {words} - {outcome.completed}/{outcome.planned} cycles "
        f"in {outcome.folder}",
    }
    return {PREFIX + k: v for k, v in told.items()}


def run_on_end(command: str, outcome: RunOutcome, profile: str, code: int) -> None:
    """Run ``command`` with the run's end in its environment; say how it went if badly."""
    env = {**os.environ, **end_environment(outcome, profile, code)}
    try:
        done = subprocess.run(command, shell=True, env=env, timeout=TIMEOUT_S, check=False)
    except subprocess.TimeoutExpired:
        err_console.print(f"  --on-end: '{command}' was stopped after {TIMEOUT_S:g} s",
                          highlight=False)  # fmt: skip
        return
    except OSError as exc:
        err_console.print(f"  --on-end: '{command}' could not run: {exc}", highlight=False)
        return
    if done.returncode != 0:
        err_console.print(f"  --on-end: '{command}' exited {done.returncode} (the run's "
                          f"exit code stays {code})", highlight=False)  # fmt: skip
