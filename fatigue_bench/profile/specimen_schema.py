"""The specimen under test and what a test record states of it (ASTM E466/E468, ISO 1099).

Identity, material, the cross-section that turns the load into a stress, the
environment, the failure criterion in words (the numbers that apply it are those of
``bench.structure.damage`` and the acceptance limits), the run-out count, and the S-N
curve that Miner's damage sum is taken against. All optional: a profile without them
still runs, and its record says what is not stated.
"""

from __future__ import annotations

from pydantic import field_validator

from .fields import Section, _f, printable


class SNCurveSpec(Section):
    """Basquin's S-N curve, N = cycles (S / amplitude) ** -exponent, for Miner's sum."""

    amplitude: float = _f(
        ..., "Reference load amplitude (N), or stress amplitude (MPa) with area_mm2", gt=0,
        le=1e9,
    )  # fmt: skip
    cycles: float = _f(..., "Cycles to failure at that amplitude", gt=0, le=1e15)
    exponent: float = _f(..., "Basquin's exponent m (the curve's slope is -1/m)", gt=0, le=50)


class Specimen(Section):
    """The specimen under test."""

    id: str = _f("", "The specimen's identity (its label)", max_length=120)
    material: str = _f("", "Material and condition (e.g. 'EN AW-6082 T6')", max_length=200)
    area_mm2: float | None = _f(
        None, "Cross-section carrying the load (mm^2): stresses in MPa = load / area", gt=0,
        le=1e7,
    )  # fmt: skip
    environment: str = _f("", "Test environment, free text (air, temperature, humidity)",
                          max_length=300)  # fmt: skip
    failure_criterion: str = _f(
        "",
        "The failure criterion in words (the numbers are the damage law's and the limits')",
        max_length=300,
    )
    runout_cycles: int | None = _f(
        None, "Cycles after which a specimen that has not failed is a run-out", ge=1, le=10**9
    )
    sn_curve: SNCurveSpec | None = _f(None, "S-N curve for Miner's damage sum (or none)")

    @field_validator("id", "material", "environment", "failure_criterion")
    @classmethod
    def _printable(cls, v: str) -> str:
        return printable(v)
