"""The ``fatigue-bench`` command: one function per subcommand, one exit-code table.

Exit codes: 0 success; 1 ran but failed acceptance; 2 bad input or usage;
3 aborted (interrupt, safety limit, lost link) with the data kept.
"""

from __future__ import annotations

import sys

import typer
from rich.console import Console

from ..profile.errors import InputError

EXIT_OK, EXIT_FAILED_ACCEPTANCE, EXIT_BAD_INPUT, EXIT_ABORTED = 0, 1, 2, 3

app = typer.Typer(
    name="fatigue-bench",
    help="Fatigue-test campaigns on electropneumatic benches (hybrid position/force control).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
# Markup is off by default: paths, profile names and messages are the user's text, and
# "[/]" or ":x:" in them must print as written (never a MarkupError, never an emoji).
# The few styled lines ask for markup and escape what they interpolate.
console = Console(soft_wrap=True, markup=False, emoji=False)
err_console = Console(stderr=True, soft_wrap=True, markup=False, emoji=False)


def parse_host_port(
    option: str, text: str, example: str, scheme: str = "", lowest: int = 1
) -> tuple[str, int]:
    """``[SCHEME]HOST:PORT`` with a usable port, or an :class:`InputError` naming ``option``
    (``lowest=0`` where port 0, any free port, makes sense: a server that says its port)."""
    host, _, port = text.removeprefix(scheme).rpartition(":")
    if host and port.isdigit() and lowest <= int(port) <= 65535:
        return host, int(port)
    why = f"port {port} is not {lowest}-65535" if host and port.isdigit() else "not HOST:PORT"
    raise InputError.single(option, f"'{text}': {why} (e.g. {example})")


def report_input_error(exc: InputError) -> None:
    """Print every problem as one paragraph on stderr."""
    n = len(exc.problems)
    err_console.print(
        f"[bold red]error:[/] {n} problem{'s' if n != 1 else ''} in the input:",
        highlight=False,
        markup=True,
    )
    for p in exc.problems:
        err_console.print(f"  {p.format()}", highlight=False, soft_wrap=True)


def _register() -> None:
    from . import (  # noqa: F401  (the commands register themselves)
        design_cmd,
        emulate_cmd,
        profiles_cmd,
        report_cmd,
        run_cmd,
        simulate_cmd,
        sweep_cmd,
    )


def main(argv: list[str] | None = None) -> None:
    """Console entry point."""
    _register()
    try:
        app(args=argv, standalone_mode=True)
    except InputError as exc:
        report_input_error(exc)
        sys.exit(EXIT_BAD_INPUT)
