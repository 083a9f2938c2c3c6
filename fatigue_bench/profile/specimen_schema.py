"""The specimen under test, the machine that tests it, and what a test record states of
them (ASTM E466/E468, E467, ISO 1099).

Identity, material and its strengths, geometry, the cross-section that turns the load
into a stress, the environment as values, the failure criterion in words (the numbers
that apply it are those of ``bench.structure.damage`` and the acceptance limits), the
run-out count, and the S-N curve that Miner's damage sum is taken against. All
optional: a profile without them still runs, and its record says what is not stated.
Every number carries its unit in its key's name, so that no value can be read two ways.
"""

from __future__ import annotations

from typing import Literal

from pydantic import ValidationInfo, field_validator, model_validator

from .fields import Section, _f, printable


class SNCurveSpec(Section):
    """Basquin's S-N curve, N = cycles (S / S_ref) ** -exponent, for Miner's sum: S_ref is
    a load amplitude (amplitude_n) or a stress amplitude (amplitude_mpa, with the
    specimen's area_mm2), at the curve's own R ratio."""

    amplitude_n: float | None = _f(
        None, "Reference load amplitude (N): give it or amplitude_mpa", gt=0, le=1e9
    )
    amplitude_mpa: float | None = _f(
        None, "Reference stress amplitude (MPa; needs specimen.area_mm2): or amplitude_n",
        gt=0, le=1e6,
    )  # fmt: skip
    cycles: float = _f(..., "Cycles to failure at that amplitude", gt=0, le=1e15)
    exponent: float = _f(..., "Basquin's exponent m (the curve's slope is -1/m)", gt=0, le=50)
    r_ratio: float = _f(
        ..., "The R ratio (valley / peak) the curve holds at: -1 fully reversed, 0 from no load",
        ge=-1e3, le=1e3,
    )  # fmt: skip
    mean_stress: Literal["none", "goodman", "gerber", "swt", "walker"] = _f(
        "none", "The mean-stress correction that brings a cycle at another mean to the curve's "
        "R (goodman and gerber need specimen.ultimate_strength_mpa and area_mm2)",
    )  # fmt: skip
    walker_gamma: float | None = _f(None, "Walker's exponent gamma (mean_stress: walker)", gt=0,
                                    le=1)  # fmt: skip

    @model_validator(mode="before")
    @classmethod
    def _no_bare_amplitude(cls, data):
        if isinstance(data, dict) and "amplitude" in data:
            raise ValueError(
                "'amplitude' has no unit and could be read two ways: write amplitude_n (a "
                "load amplitude in N) or amplitude_mpa (a stress amplitude in MPa, with "
                "specimen.area_mm2)"
            )
        return data

    @model_validator(mode="after")
    def _one_amplitude(self):
        if (self.amplitude_n is None) == (self.amplitude_mpa is None):
            raise ValueError("give exactly one of amplitude_n (N) and amplitude_mpa (MPa)")
        if self.r_ratio == 1.0:
            raise ValueError("r_ratio 1 is a static load, not a fatigue curve")
        if (self.mean_stress == "walker") != (self.walker_gamma is not None):
            raise ValueError("walker_gamma goes with mean_stress: walker, and it needs it")
        return self


class Geometry(Section):
    """The specimen's geometry, as stated (E466 asks the report to give it)."""

    type: str = _f("", "The specimen's type or drawing (e.g. 'E466 flat, Fig. 2')",
                   max_length=200)  # fmt: skip
    gauge_length_mm: float | None = _f(None, "Gauge length (mm)", gt=0, le=1e5)
    width_mm: float | None = _f(None, "Gauge width (mm)", gt=0, le=1e5)
    thickness_mm: float | None = _f(None, "Gauge thickness (mm)", gt=0, le=1e5)
    diameter_mm: float | None = _f(None, "Gauge diameter (mm), for a round specimen", gt=0,
                                   le=1e5)  # fmt: skip
    kt: float | None = _f(None, "Stress concentration factor Kt (1: unnotched)", ge=1, le=100)

    @field_validator("type")
    @classmethod
    def _printable(cls, v: str) -> str:
        return printable(v)


class Specimen(Section):
    """The specimen under test."""

    id: str = _f("", "The specimen's identity (its label)", max_length=120)
    material: str = _f("", "Material and condition (e.g. 'EN AW-6082 T6')", max_length=200)
    ultimate_strength_mpa: float | None = _f(None, "Ultimate tensile strength (MPa)", gt=0,
                                             le=1e5)  # fmt: skip
    yield_strength_mpa: float | None = _f(None, "Yield (0.2 % proof) strength (MPa)", gt=0,
                                          le=1e5)  # fmt: skip
    preparation: str = _f("", "How the specimen was made and finished (machining, polish)",
                          max_length=300)  # fmt: skip
    geometry: Geometry = Geometry()
    area_mm2: float | None = _f(
        None, "Cross-section carrying the load (mm^2): stresses in MPa = load / area", gt=0,
        le=1e7,
    )  # fmt: skip
    environment: str = _f("", "Test environment, free text (air, medium)", max_length=300)
    temperature_c: float | None = _f(None, "Test temperature (degC)", ge=-273.15, le=2000)
    humidity_pct: float | None = _f(None, "Relative humidity (%)", ge=0, le=100)
    failure_criterion: str = _f(
        "",
        "The failure criterion in words (the numbers are the damage law's and the limits')",
        max_length=300,
    )
    runout_cycles: int | None = _f(
        None, "Cycles after which a specimen that has not failed is a run-out", ge=1, le=10**9
    )
    sn_curve: SNCurveSpec | None = _f(None, "S-N curve for Miner's damage sum (or none)")

    @field_validator("id", "material", "preparation", "environment", "failure_criterion")
    @classmethod
    def _printable(cls, v: str) -> str:
        return printable(v)

    @field_validator("sn_curve")
    @classmethod
    def _stress_curve_needs_area(cls, v: SNCurveSpec | None, info: ValidationInfo):
        if v is not None and v.amplitude_mpa is not None and info.data.get("area_mm2") is None:
            raise ValueError(
                "amplitude_mpa is a stress: it needs specimen.area_mm2 (the cross-section "
                "that turns the load into a stress), or give the curve as amplitude_n"
            )
        if v is not None and v.mean_stress in ("goodman", "gerber") and (
            info.data.get("ultimate_strength_mpa") is None or info.data.get("area_mm2") is None
        ):
            raise ValueError(
                f"mean_stress: {v.mean_stress} weighs the mean against the ultimate strength: "
                "it needs specimen.ultimate_strength_mpa and specimen.area_mm2 (or use swt "
                "or walker, which need neither)"
            )
        return v


class Machine(Section):
    """The testing machine as the lab states it (E467's force verification, the load
    cell's calibration): the record carries it as written."""

    id: str = _f("", "The machine's identity (asset number, frame)", max_length=120)
    load_cell: str = _f("", "The load cell (make, model, serial, capacity)", max_length=200)
    force_verification: str = _f(
        "", "Its force verification (e.g. 'ASTM E467, 2026-11-02, within 1 %')", max_length=300
    )
    load_cell_calibration: str = _f(
        "", "The load cell's calibration (standard, date, class)", max_length=300
    )

    @field_validator("id", "load_cell", "force_verification", "load_cell_calibration")
    @classmethod
    def _printable(cls, v: str) -> str:
        return printable(v)
