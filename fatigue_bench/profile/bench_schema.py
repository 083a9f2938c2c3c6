"""The bench sections of a profile: the cylinder, its valves, friction, the structure,
the sensors (docs/bench.md, section 1). The defaults are the default bench."""

from __future__ import annotations

from typing import Literal

from pydantic import model_validator

from .fields import Section, _f


class Valve(Section):
    """The two three-way proportional servo-distributors (ISO 6358 flow)."""

    c_max_m3_s_pa: float = _f(1.0e-8, "Sonic conductance at full opening", gt=0, le=1e-5)
    critical_ratio: float = _f(0.3, "Critical pressure ratio b of ISO 6358", gt=0, lt=0.999)
    c_leak_in_m3_s_pa: float = _f(
        2.0e-10, "Leak conductance from supply, closed spool", ge=0, le=1e-6
    )
    c_leak_out_m3_s_pa: float = _f(
        3.0e-10, "Leak conductance to exhaust, closed spool", ge=0, le=1e-6
    )
    laminar_ratio: float = _f(
        0.999, "Pressure ratio above which the flow is laminar (linear)", gt=0.9, lt=1.0
    )
    u_max_v: float = _f(10.0, "Command saturation (both signs)", gt=0, le=100)
    dynamics: bool = _f(True, "Simulate the spool as a second-order lag")
    natural_frequency_hz: float = _f(200.0, "Spool natural frequency", gt=0, le=5000)
    damping_ratio: float = _f(0.7, "Spool damping ratio", gt=0, le=10)


class Friction(Section):
    """Viscous friction plus dry friction with stiction (Karnopp stick band)."""

    viscous_n_s_m: float = _f(70.0, "Viscous friction coefficient f_v", ge=0, le=1e5)
    coulomb_n: float = _f(25.0, "Coulomb (sliding) friction F_c", ge=0, le=1e5)
    static_n: float = _f(35.0, "Static (breakaway) friction F_s, at least F_c", ge=0, le=1e5)
    stribeck_velocity_m_s: float = _f(0.01, "Stribeck velocity v_s", gt=0, le=10)
    stick_velocity_m_s: float = _f(
        1.0e-4,
        "Karnopp stick band of the smooth right-hand side (plant.model.derivatives) that "
        "outside integrators use; the simulation holds a stuck carriage exactly",
        gt=0,
        le=0.01,
    )

    @model_validator(mode="after")
    def _static_at_least_coulomb(self):
        if self.static_n < self.coulomb_n:
            raise ValueError(
                f"static_n ({self.static_n} N) must be at least coulomb_n ({self.coulomb_n} N)"
            )
        return self


class EndStops(Section):
    """The cylinder's own end stops at +-stroke/2 (stiff spring-dampers)."""

    stiffness_n_m: float = _f(5.0e7, "End-stop contact stiffness", gt=0, le=1e10)
    damping_n_s_m: float = _f(2.0e3, "End-stop contact damping", ge=0, le=1e7)


class Damage(Section):
    """The specimen's damage law (Kachanov), see ``plant/specimen.py``."""

    enabled: bool = _f(False, "Let the specimen's stiffness fall with accumulated damage")
    reference_force_n: float = _f(
        250.0, "F_ref: the peak force of the reference fatigue life", gt=0, le=1e7
    )
    reference_cycles: float = _f(
        1.0e6, "N_ref: cycles to failure at F_ref, without acceleration", gt=0, le=1e12
    )
    exponent: float = _f(4.0, "m: exponent of the damage law (Basquin)", gt=0, le=50)
    failure_stiffness_ratio: float = _f(
        0.5,
        "Failed when the measured stiffness falls below this share of the reference cycle's",
        gt=0,
        lt=1,
    )
    failure_load_ratio: float = _f(
        0.2, "Failed when the cycle's peak load is below this share of the plateau", ge=0, lt=1
    )


class Structure(Section):
    """What the carriage presses on: a rigid wall or a compliant specimen."""

    kind: Literal["rigid", "specimen"] = _f("rigid", "rigid wall or compliant specimen")
    position_m: float = _f(0.2272, "Contact position y_s (0 = mid-stroke)", ge=-5, le=5)
    stiffness_n_m: float = _f(5.0e7, "Contact stiffness k_s", gt=0, le=1e10)
    damping_n_s_m: float = _f(2.0e3, "Contact damping c_s", ge=0, le=1e7)
    stop_area_m2: float = _f(
        0.0, "S_stop of the paper's Eq. 7 (area of the structure under atmosphere)", ge=0, le=1
    )
    damage: Damage = Damage()


class Sensors(Section):
    """What a real bench measures; the controller sees only these."""

    position_resolution_m: float = _f(
        1.0e-5, "Encoder resolution (quantisation step)", ge=0, le=0.01
    )
    position_noise_m: float = _f(1.0e-5, "Position noise, 1 sigma", ge=0, le=0.01)
    pressure_noise_pa: float = _f(
        1.0e3, "Noise of each chamber pressure sensor, 1 sigma", ge=0, le=1e5
    )
    load_cell: bool = _f(True, "A load cell measures the contact force (truth for the report)")
    load_cell_noise_n: float = _f(0.5, "Load-cell noise, 1 sigma", ge=0, le=1e4)


class Bench(Section):
    """The electropneumatic bench (``docs/bench.md`` section 1)."""

    stroke_m: float = _f(0.5, "Cylinder stroke L; position runs from -L/2 to +L/2", gt=0, le=5)
    mass_kg: float = _f(17.0, "Total moving mass M", gt=0, le=1e4)
    bore_m: float = _f(0.040, "Piston diameter", gt=0, le=1)
    rod_m: float = _f(0.016, "Rod diameter (on the N side)", ge=0, le=1)
    dead_volume_p_m3: float = _f(2.0e-5, "Dead volume of chamber P", gt=0, le=1)
    dead_volume_n_m3: float = _f(2.0e-5, "Dead volume of chamber N", gt=0, le=1)
    supply_pressure_pa: float = _f(7.0e5, "Supply pressure (absolute)", gt=0, le=5e6)
    atmospheric_pressure_pa: float = _f(1.0e5, "Atmospheric pressure (absolute)", gt=0, le=2e5)
    polytropic_index: float = _f(1.2, "Polytropic coefficient k", ge=1, le=1.4)
    gas_constant_j_kg_k: float = _f(287.0, "Gas constant r of air", gt=0, le=1e4)
    temperature_k: float = _f(293.15, "Supply and chamber temperature T", gt=0, le=600)
    valve: Valve = Valve()
    friction: Friction = Friction()
    end_stops: EndStops = EndStops()
    structure: Structure = Structure()
    sensors: Sensors = Sensors()

    @model_validator(mode="after")
    def _rod_thinner_than_bore(self):
        if self.rod_m >= self.bore_m:
            raise ValueError(
                f"rod_m ({self.rod_m} m) must be smaller than bore_m ({self.bore_m} m)"
            )
        if self.supply_pressure_pa <= self.atmospheric_pressure_pa:
            raise ValueError(
                f"supply_pressure_pa ({self.supply_pressure_pa} Pa) must exceed "
                f"atmospheric_pressure_pa ({self.atmospheric_pressure_pa} Pa)"
            )
        return self
