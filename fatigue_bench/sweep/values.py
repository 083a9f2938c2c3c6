"""What a sweep varies, as typed: a key's values (a list or a range) and its dispersion
(uniform within +-X %, or log-normal), parsed with errors that name the option."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import yaml

from ..profile.errors import InputError

__all__ = ["ARMS", "Dispersion", "as_dispersion", "check_arm", "parse_dispersion",
           "parse_values"]  # fmt: skip


#: what a sweep may vary besides a profile's keys: the profile itself (a bundled name or
#: a file), and what the controller is designed on (the card, or the card the variant's
#: bench identifies first). Varied, they pair: every profile and design meets the same
#: drawn plants.
ARMS = {"profile": None, "design": ("card", "identified")}


def check_arm(key: str, values: list, label: str = "--vary") -> None:
    """An InputError when an arm's values are not among those it takes."""
    valid = ARMS.get(key)
    for value in values if valid else []:
        if value not in valid:
            raise InputError.single(label, f"{key} '{value}' is not one of {', '.join(valid)}")


def parse_values(key: str, text: str) -> list:
    """``"V1,V2,..."`` (YAML scalars) or ``"START:STOP:STEP"`` (inclusive of STOP)."""
    if ":" in text and "," not in text:
        try:
            start, stop, step = (float(x) for x in text.split(":"))
        except ValueError:
            raise InputError.single(
                "--vary",
                f"{key}={text}: a range is START:STOP:STEP of "
                "three numbers, e.g. 0.2260:0.2270:0.0001",
            ) from None
        if step <= 0 or stop < start:
            raise InputError.single("--vary", f"{key}={text}: needs STEP > 0 and STOP >= START")
        n = int(math.floor((stop - start) / step + 1e-9)) + 1
        if n > 10_000:
            raise InputError.single("--vary", f"{key}={text} makes {n} values; at most 10000")
        return [round(start + i * step, 12) for i in range(n)]
    values = [yaml.safe_load(v) for v in text.split(",") if v.strip()]
    if not values:
        raise InputError.single("--vary", f"{key}={text}: give at least one value")
    return values


class Dispersion(NamedTuple):
    """How a key's value is drawn around its nominal: ``uniform`` within +-``width`` (a
    fraction) of it, ``shift``: uniform within +-``width`` in the key's own unit (a
    position, say), or ``lognormal``: ln(value) normal with standard deviation ``width``
    and the nominal as median (a specimen's life, say)."""

    law: str
    width: float

    def variate(self, rng: np.random.Generator) -> float:
        """The random part of a draw, apart from the nominal it applies to (so that one
        plant's draw serves every arm of a sweep, whatever their nominals)."""
        if self.law == "lognormal":
            return float(rng.standard_normal())
        return float(rng.uniform(-1.0, 1.0))

    def apply(self, nominal: float, z: float) -> float:
        if self.law == "lognormal":
            return float(nominal) * math.exp(self.width * z)
        if self.law == "shift":
            return float(nominal) + self.width * z
        return float(nominal) * (1.0 + self.width * z)

    def draw(self, nominal: float, rng: np.random.Generator) -> float:
        return self.apply(nominal, self.variate(rng))

    def text(self) -> str:
        if self.law == "lognormal":
            return f"lognormal({self.width:g})"
        if self.law == "shift":
            return f"+-{self.width:g}"
        return f"+-{self.width * 100:g}%"


def as_dispersion(stored) -> Dispersion:
    """A dispersion as a sweep folder stores it (a fraction: uniform, as sweeps first did)."""
    if isinstance(stored, int | float):
        return Dispersion("uniform", float(stored))
    return Dispersion(str(stored[0]), float(stored[1]))


def parse_dispersion(text: str) -> Dispersion:
    """``+-X%`` (uniform within X % of the value), ``+-X`` (uniform within X of it, in
    the key's own unit) or ``lognormal(S)`` (the value's logarithm normal with standard
    deviation S, the nominal as median)."""
    t = text.replace(" ", "")
    if t.startswith("lognormal(") and t.endswith(")"):
        try:
            sd = float(t[len("lognormal(") : -1])
        except ValueError:
            sd = float("nan")
        if not 0 < sd <= 3:
            raise InputError.single(
                "--disperse", f"'{text}': S in lognormal(S) is the standard deviation of "
                "ln(value), a number > 0 and <= 3 (e.g. lognormal(0.3))",
            )  # fmt: skip
        return Dispersion("lognormal", sd)
    if t.startswith("+-") and not t.endswith("%"):
        try:
            x = float(t[2:])
        except ValueError:
            x = float("nan")
        if not (math.isfinite(x) and x > 0):
            raise InputError.single(
                "--disperse", f"'{text}': X in +-X (a shift in the key's own unit) must be a "
                "number > 0, e.g. +-0.002 for 2 mm on a position in metres",
            )  # fmt: skip
        return Dispersion("shift", x)
    if not (t.startswith("+-") and t.endswith("%")):
        raise InputError.single(
            "--disperse", f"'{text}' is not +-X%, +-X or lognormal(S) (e.g. +-5% of the "
            "value, +-0.002 in the key's unit, lognormal(0.3))",
        )  # fmt: skip
    try:
        x = float(t[2:-1])
    except ValueError:
        raise InputError.single("--disperse", f"'{text}': X in +-X% must be a number") from None
    if not 0 < x < 100:
        raise InputError.single("--disperse", f"'{text}': X must be between 0 and 100")
    return Dispersion("uniform", x / 100)


_MISSING = object()


def dotted(data: dict, key: str, default=_MISSING):
    """The value of a dotted profile key (``bench.mass_kg``) in a profile's plain data;
    ``default`` when the data has no such key (a KeyError when no default is given)."""
    node = data
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            if default is _MISSING:
                raise KeyError(key)
            return default
        node = node[part]
    return node
