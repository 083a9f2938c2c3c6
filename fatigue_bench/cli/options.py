"""Options shared by several commands, and reading them into library values."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..profile.errors import InputError

PlantOption = Annotated[
    str | None,
    typer.Option(
        "--plant",
        help="simulated (the default), or udp://HOST:PORT for a bench (or "
        "'fatigue-bench emulate') behind the hardware link (add ?executes=device for a "
        "device that runs the controller step itself), or NAME:ARG for a bench plug-in; "
        "a resumed run goes on on its own plant.",
    ),
]
JunitOption = Annotated[
    Path | None,
    typer.Option(
        "--junit",
        help="Also write the acceptance verdict to FILE as JUnit XML (one test case per "
        "limit, failed with its failing cycles), for CI test reporters.",
    ),
]
SetOption = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        metavar="KEY=VALUE",
        help="KEY=VALUE: set a dotted profile key, e.g. "
        "references.switch.threshold_m=0.2265 (repeatable; a run keeps the result in its "
        "profile.yaml).",
    ),
]

#: the longest value of a --set option that is read
MAX_SET_VALUE = 4096


def parse_assignment(
    option: str, text: str, example: str = "references.switch.threshold_m=0.2260:0.2270:0.0001"
) -> tuple[str, str]:
    key, sep, value = text.partition("=")
    if not sep or not key.strip() or not value.strip():
        raise InputError.single(option, f"'{text}' is not KEY=VALUE (e.g. {example})")
    return key.strip(), value.strip()


def settings(items: list[str] | None) -> dict:
    """``--set KEY=VALUE`` options as {key: value}, each value read as a YAML scalar."""
    from ..profile.yaml_source import scalar

    out = {}
    for text in items or []:
        key, value = parse_assignment("--set", text, "references.switch.threshold_m=0.2265")
        if len(value) > MAX_SET_VALUE:
            raise InputError.single("--set", f"'{key}': the value is longer than {MAX_SET_VALUE}")
        out[key] = scalar("--set", key, value)
    return out
