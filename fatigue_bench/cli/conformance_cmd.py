"""``conformance``: drive a device through every obligation of docs/hardware-link.md."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..profile import InputError
from .app import EXIT_FAILED_ACCEPTANCE, app, console, parse_host_port

_Url = Annotated[str, typer.Argument(help="The device: udp://HOST:PORT.")]
_KeyFile = Annotated[
    Path | None,
    typer.Option("--key-file", help="The shared key's file (else FATIGUE_BENCH_LINK_KEY_FILE "
                 "or FATIGUE_BENCH_LINK_KEY; none: an unkeyed link)."),
]  # fmt: skip
_Junit = Annotated[Path | None, typer.Option("--junit", help="Write the results as JUnit XML.")]
_Markdown = Annotated[
    Path | None, typer.Option("--markdown", help="Write the results as a Markdown table.")
]
_Only = Annotated[
    str | None,
    typer.Option("--only", help="Comma-separated obligation ids or families (e.g. C7,jobs)."),
]
_Int = Annotated[int, typer.Option(min=1)]


@app.command()
def conformance(
    url: _Url,
    key_file: _KeyFile = None,
    junit: _Junit = None,
    markdown: _Markdown = None,
    only: _Only = None,
    name: Annotated[
        str | None, typer.Option("--name", help="What the device is, for the Markdown table.")
    ] = None,
    period_us: Annotated[
        int, typer.Option("--period-us", min=1, help="The device's period.")
    ] = 1000,
    u_max: Annotated[float, typer.Option("--u-max", min=0.0, help="Its valve range, V.")] = 10.0,
    watchdog_periods: Annotated[
        int, typer.Option("--watchdog-periods", min=1, help="Its watchdog, periods.")
    ] = 20,
    heartbeat_periods: Annotated[
        int, typer.Option("--heartbeat-periods", min=1, help="Its heartbeat timeout, periods.")
    ] = 100,
) -> None:
    """Drive the device at URL through every obligation of docs/hardware-link.md and print
    each one held or broken, with its figure. Exit 0 when every obligation holds, 1 when
    one is broken. Run it against a device that no host uses: it opens and closes many
    sessions, enables the bench at 0 V and runs short jobs of the smoke profile."""
    from ..conformance.suite import junit as write_junit
    from ..conformance.suite import markdown as table
    from ..conformance.suite import run_all

    t = _target(url, key_file, period_us, u_max, watchdog_periods, heartbeat_periods)
    console.print(f"conformance of {url} ({'keyed' if t.key else 'unkeyed'}), obligations of "
                  "docs/hardware-link.md", highlight=False)  # fmt: skip

    wanted = {x.strip() for x in only.split(",")} if only else None
    results = run_all(t, wanted, _line)
    if not results:
        raise InputError.single("--only", f"'{only}' names no obligation or family")
    broken = [r for r in results if r.verdict == "broken"]
    held_n = sum(r.verdict == "held" for r in results)
    console.print(f"{held_n} held, {len(broken)} broken, {len(results) - held_n - len(broken)} "
                  f"not applicable, of {len(results)} obligations", highlight=False)  # fmt: skip
    if junit is not None:
        write_junit(results, url, junit)
    if markdown is not None:
        markdown.write_text(table(results, name or url))
    if broken:
        raise typer.Exit(EXIT_FAILED_ACCEPTANCE)


def _line(r) -> None:
    """One obligation's result, as soon as it is known."""
    mark = {"held": "held  ", "broken": "BROKEN", "not applicable": "n/a   "}[r.verdict]
    console.print(f"  {r.obligation.id:<4} {mark}  {r.obligation.text}: {r.figure}",
                  highlight=False, soft_wrap=True)  # fmt: skip


def _target(url, key_file, period_us, u_max, watchdog_periods, heartbeat_periods):
    """The device under test, once it answers a HELLO; InputError for a wrong URL or key,
    or a device that does not answer."""
    from ..conformance.client import Target
    from ..conformance.suite import reachable
    from ..link import protocol as P

    if not url.startswith("udp://"):
        raise InputError.single("URL", f"'{url}': expected udp://HOST:PORT")
    host, port = parse_host_port("URL", url[len("udp://") :], "udp://127.0.0.1:8750")
    try:
        key = key_file.read_bytes().strip() if key_file else P.key_from_environment()
    except (OSError, ValueError) as exc:
        raise InputError.single("the link key", str(exc)) from None
    if key is not None and len(key) < 16:
        raise InputError.single("--key-file", f"{key_file}: a link key is at least 16 bytes")
    t = Target(host, port, key, period_us, u_max, watchdog_periods, heartbeat_periods)
    if not reachable(t):
        raise InputError.single("URL", f"no device answered a HELLO at {host}:{port} within "
                                "2 s: is it running there, with the same key?")  # fmt: skip
    return t
