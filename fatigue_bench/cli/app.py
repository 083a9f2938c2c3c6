"""The ``fatigue-bench`` command: one function per subcommand, one exit-code table.

Exit codes: 0 success; 1 ran but failed acceptance; 2 bad input or usage;
3 aborted (interrupt, safety limit, lost link) with the data kept.
"""

from __future__ import annotations

import inspect
import sys

import typer
from rich.console import Console

try:  # typer vendors click from 0.2x on; before, it used click itself
    from typer._click import exceptions as click_errors
except ImportError:  # pragma: no cover
    from click import exceptions as click_errors

from ..profile.errors import InputError

EXIT_OK, EXIT_FAILED_ACCEPTANCE, EXIT_BAD_INPUT, EXIT_ABORTED = 0, 1, 2, 3
#: the exit code of a Ctrl-C that no command caught (typer's, the shells' convention)
EXIT_SIGINT = 130

app = typer.Typer(
    name="fatigue-bench",
    help="Fatigue-test campaigns on electropneumatic benches (hybrid position/force control).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _version(asked: bool) -> None:
    if asked:
        from importlib.metadata import PackageNotFoundError, version

        try:
            typer.echo(f"fatigue-bench {version('fatigue-bench')}")
        except PackageNotFoundError:  # run from a source tree that is not installed
            typer.echo("fatigue-bench (not installed)")
        raise typer.Exit(EXIT_OK)


@app.callback()
def _options(
    show_version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Fatigue-test campaigns on electropneumatic benches (hybrid position/force control)."""


# Markup is off by default: paths, profile names and messages are the user's text, and
# "[/]" or ":x:" in them must print as written (never a MarkupError, never an emoji).
# The few styled lines ask for markup and escape what they interpolate.


def _shown_type(shown):
    """What --help shows beside a parameter, in a user's words rather than Python's: no
    '<bool>' beside a flag (it takes no value), '<str>...' for a repeatable value instead
    of '<list[str]>', '<int>' for a bounded one (its bounds follow in brackets)."""

    def display(self, ctx):
        if getattr(self, "is_flag", False):
            return None
        text = shown(self, ctx)
        if text and text.startswith("<list[") and text.endswith("]>"):
            text = f"<{text[6:-2]}>..."
        return text.replace(" range>", ">") if text else text

    return display


for _kind in (typer.core.TyperOption, typer.core.TyperArgument):
    _kind.display_type_rich = _shown_type(_kind.display_type_rich)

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
        conformance_cmd,
        design_cmd,
        emulate_cmd,
        hold_cmd,
        identify_cmd,
        inspect_cmd,
        profiles_cmd,
        report_cmd,
        run_cmd,
        simulate_cmd,
        sweep_cmd,
        watch_cmd,
    )

    for command in app.registered_commands:  # typer keeps a docstring's line breaks
        command.help = command.help or _reflowed(inspect.getdoc(command.callback) or "")


def _reflowed(doc: str) -> str:
    """A docstring's paragraphs, each on one line, for the terminal to wrap."""
    return "\n\n".join(" ".join(p.split()) for p in doc.split("\n\n"))


def main(argv: list[str] | None = None) -> None:
    """Console entry point. Every mistake of the user's, in the command line (click's
    usage errors) or in the files it names, prints in one style, exit code 2."""
    from .._cache import configure

    configure()  # numba's cache of this source tree, before numba is imported
    _register()
    try:
        code = app(args=argv, standalone_mode=False)
    except InputError as exc:
        report_input_error(exc)
        sys.exit(EXIT_BAD_INPUT)
    except click_errors.NoArgsIsHelpError as exc:
        exc.show()  # the help itself
        sys.exit(EXIT_BAD_INPUT)
    except click_errors.ClickException as exc:
        where = exc.ctx.command_path if getattr(exc, "ctx", None) else "fatigue-bench"
        message = exc.format_message().rstrip(".")
        report_input_error(InputError.single(where, f"{message} (see '{where} --help')"))
        sys.exit(EXIT_BAD_INPUT)
    except typer.Abort:
        err_console.print("interrupted", highlight=False)
        sys.exit(EXIT_ABORTED)
    if code == EXIT_SIGINT:  # typer turns a Ctrl-C no command caught into 130, silently
        err_console.print("interrupted (Ctrl-C)", highlight=False)
    sys.exit(code if isinstance(code, int) else EXIT_OK)
